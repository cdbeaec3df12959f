%YAML:1.0
---
names: [ c1, c2 ]
K_c1: !!opencv-matrix
  rows: 3
  cols: 3
  dt: d
  data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]
dist_c1: !!opencv-matrix
  rows: 1
  cols: 5
  dt: d
  data: [ 0.1, 0., 0., 0., 0. ]
H_c1: 480
W_c1: 640
K_c2: !!opencv-matrix
  rows: 3
  cols: 3
  dt: d
  data: [ 510., 0., 320., 0., 510., 240., 0., 0., 1. ]

---8<---
%YAML:1.0
---
R_c1: !!opencv-matrix
  rows: 3
  cols: 1
  dt: d
  data: [ 0., 0.1, 0. ]
T_c1: !!opencv-matrix
  rows: 3
  cols: 1
  dt: d
  data: [ 0., 0., 1. ]
Rot_c2: !!opencv-matrix
  rows: 3
  cols: 3
  dt: d
  data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
T_c2: !!opencv-matrix
  rows: 3
  cols: 1
  dt: d
  data: [ 1., 0., 1. ]
