%YAML 1.2
---
image_width: 960
image_height: 720
camera_model: fisheye
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 589.34879694026188, 0., 482.38650808247399, 0.,
       589.52015523217483, 357.07005907802244, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 4
   dt: d
   data: [ 0.023261522499626625, -0.015016150105087027,
       0.015147088623249878, -0.0076840190759183222 ]
rms_px: 0.081834544946027224
views_used: 14
coverage_cells: 1.
