%YAML 1.2
---
image_width: 960
image_height: 720
camera_model: fisheye
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 590., 0., 482.75, 0., 590.23599999999999, 357.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 4
   dt: d
   data: [ 0.021000000000000001, -0.0067999999999999996,
       0.0020999999999999999, -0.00042000000000000002 ]
