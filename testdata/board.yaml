%YAML:1.0
---
type: charuco
squares_x: 5
squares_y: 7
square_size: 2.0000000000000001e-01
marker_size: 1.4000000000000001e-01
dictionary: DICT_4X4_50
legacy_pattern: 0
inverted: 0
back_first_marker_id: 17
thickness: 5.0000000000000001e-03
