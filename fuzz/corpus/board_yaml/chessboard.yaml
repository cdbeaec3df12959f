%YAML:1.0
---
type: chessboard
inner_corners_x: 9
inner_corners_y: 6
square_size: 0.025
