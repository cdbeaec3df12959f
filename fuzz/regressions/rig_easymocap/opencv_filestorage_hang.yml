%YAML:1.
  cols: ]

--~-8<---
%YAML:1.
K_1: !!opec1+:ncv 