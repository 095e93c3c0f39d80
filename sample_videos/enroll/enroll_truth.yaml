truth_version: 1
seed: 1
views:
- {image: bowl/view_1.jpg, label: bowl, x_mm: 186.91, y_mm: 14.14, yaw_rad: 2.1733}
- {image: bowl/view_2.jpg, label: bowl, x_mm: 171.81, y_mm: 105.95, yaw_rad: 3.2813}
- {image: bowl/view_3.jpg, label: bowl, x_mm: 53.91, y_mm: 73.78, yaw_rad: 4.6455}
- {image: bowl/view_4.jpg, label: bowl, x_mm: 108.16, y_mm: -6.46, yaw_rad: 5.6958}
- {image: bowl/view_5.jpg, label: bowl, x_mm: 218.56, y_mm: 15.17, yaw_rad: 7.2559}
- {image: cereal/view_1.jpg, label: cereal, x_mm: 163.91, y_mm: 117.38, yaw_rad: 5.3194}
- {image: cereal/view_2.jpg, label: cereal, x_mm: 93.49, y_mm: 51.84, yaw_rad: 6.7139}
- {image: cereal/view_3.jpg, label: cereal, x_mm: 112.16, y_mm: 33.84, yaw_rad: 7.8305}
- {image: cereal/view_4.jpg, label: cereal, x_mm: 213.01, y_mm: 40.96, yaw_rad: 9.1233}
- {image: cereal/view_5.jpg, label: cereal, x_mm: 150.57, y_mm: 24.35, yaw_rad: 10.6251}
- {image: chocolate/view_1.jpg, label: chocolate, x_mm: 75.12, y_mm: 71.71, yaw_rad: 1.3622}
- {image: chocolate/view_2.jpg, label: chocolate, x_mm: 123.85, y_mm: 121.47, yaw_rad: 2.5558}
- {image: chocolate/view_3.jpg, label: chocolate, x_mm: 170.03, y_mm: 36.61, yaw_rad: 4.1415}
- {image: chocolate/view_4.jpg, label: chocolate, x_mm: 211.98, y_mm: 68.36, yaw_rad: 5.1746}
- {image: chocolate/view_5.jpg, label: chocolate, x_mm: 215.66, y_mm: 82.99, yaw_rad: 6.4396}
- {image: coffee/view_1.jpg, label: coffee, x_mm: 67.91, y_mm: 34.21, yaw_rad: 5.727}
- {image: coffee/view_2.jpg, label: coffee, x_mm: 164.77, y_mm: 54.05, yaw_rad: 7.1668}
- {image: coffee/view_3.jpg, label: coffee, x_mm: 59.35, y_mm: 51.55, yaw_rad: 8.2771}
- {image: coffee/view_4.jpg, label: coffee, x_mm: 75.28, y_mm: 20.96, yaw_rad: 9.8394}
- {image: coffee/view_5.jpg, label: coffee, x_mm: 49.9, y_mm: 16.85, yaw_rad: 10.8764}
- {image: cup/view_1.jpg, label: cup, x_mm: 134.24, y_mm: 99.14, yaw_rad: -0.1047}
- {image: cup/view_2.jpg, label: cup, x_mm: 187.93, y_mm: 117.97, yaw_rad: 1.1634}
- {image: cup/view_3.jpg, label: cup, x_mm: 97.43, y_mm: 32.24, yaw_rad: 2.719}
- {image: cup/view_4.jpg, label: cup, x_mm: 119.71, y_mm: 45.5, yaw_rad: 3.9825}
- {image: cup/view_5.jpg, label: cup, x_mm: 195.17, y_mm: 82.86, yaw_rad: 4.9012}
- {image: glass/view_1.jpg, label: glass, x_mm: 200.62, y_mm: 9.4, yaw_rad: 1.3359}
- {image: glass/view_2.jpg, label: glass, x_mm: 184.75, y_mm: 49.45, yaw_rad: 2.3901}
- {image: glass/view_3.jpg, label: glass, x_mm: 98.49, y_mm: 111.93, yaw_rad: 3.6225}
- {image: glass/view_4.jpg, label: glass, x_mm: 219.96, y_mm: 19.53, yaw_rad: 5.1023}
- {image: glass/view_5.jpg, label: glass, x_mm: 199.1, y_mm: 80.06, yaw_rad: 6.1363}
- {image: juice/view_1.jpg, label: juice, x_mm: 49.45, y_mm: 16.6, yaw_rad: 0.7016}
- {image: juice/view_2.jpg, label: juice, x_mm: 121.98, y_mm: 23.92, yaw_rad: 1.7226}
- {image: juice/view_3.jpg, label: juice, x_mm: 60.25, y_mm: 23.83, yaw_rad: 2.9581}
- {image: juice/view_4.jpg, label: juice, x_mm: 117.73, y_mm: 17.18, yaw_rad: 4.332}
- {image: juice/view_5.jpg, label: juice, x_mm: 148.75, y_mm: 99.69, yaw_rad: 5.6901}
- {image: milk/view_1.jpg, label: milk, x_mm: 203.1, y_mm: 122.22, yaw_rad: 6.3673}
- {image: milk/view_2.jpg, label: milk, x_mm: 101.73, y_mm: 98.03, yaw_rad: 7.3619}
- {image: milk/view_3.jpg, label: milk, x_mm: 204.47, y_mm: 86.16, yaw_rad: 8.8282}
- {image: milk/view_4.jpg, label: milk, x_mm: 208.15, y_mm: 32.09, yaw_rad: 9.9797}
- {image: milk/view_5.jpg, label: milk, x_mm: 79.5, y_mm: 20.94, yaw_rad: 11.4236}
- {image: plate/view_1.jpg, label: plate, x_mm: 166.7, y_mm: 83.6, yaw_rad: 2.9503}
- {image: plate/view_2.jpg, label: plate, x_mm: 199.27, y_mm: 49.25, yaw_rad: 4.377}
- {image: plate/view_3.jpg, label: plate, x_mm: 88.01, y_mm: 82.97, yaw_rad: 5.3827}
- {image: plate/view_4.jpg, label: plate, x_mm: 142.28, y_mm: 118.36, yaw_rad: 6.7918}
- {image: plate/view_5.jpg, label: plate, x_mm: 131.79, y_mm: 64.43, yaw_rad: 8.2265}
- {image: spoon/view_1.jpg, label: spoon, x_mm: 155.01, y_mm: -13.29, yaw_rad: 1.4791}
- {image: spoon/view_2.jpg, label: spoon, x_mm: 81.02, y_mm: 101.66, yaw_rad: 2.5941}
- {image: spoon/view_3.jpg, label: spoon, x_mm: 103.56, y_mm: 1.1, yaw_rad: 4.0562}
- {image: spoon/view_4.jpg, label: spoon, x_mm: 106.85, y_mm: 28.94, yaw_rad: 5.0697}
- {image: spoon/view_5.jpg, label: spoon, x_mm: 123.29, y_mm: 80.17, yaw_rad: 6.6826}
- {image: sugar/view_1.jpg, label: sugar, x_mm: 93.77, y_mm: 76.25, yaw_rad: 2.0536}
- {image: sugar/view_2.jpg, label: sugar, x_mm: 149.87, y_mm: 1.91, yaw_rad: 3.078}
- {image: sugar/view_3.jpg, label: sugar, x_mm: 72.26, y_mm: -0.69, yaw_rad: 4.4321}
- {image: sugar/view_4.jpg, label: sugar, x_mm: 50.05, y_mm: 27.23, yaw_rad: 5.8124}
- {image: sugar/view_5.jpg, label: sugar, x_mm: 93.9, y_mm: 39.19, yaw_rad: 6.9425}
camera:
  image_width: 640
  image_height: 480
  camera_matrix:
  - [521.203606, 0.0, 322.024604]
  - [0.0, 521.203606, 238.996639]
  - [0.0, 0.0, 1.0]
  distortion_model: plumb_bob
  distortion_coefficients: [0.12640714, -0.35279303, 0.00242418, 0.0009764, 0.19517811]
  counter_to_camera:
    R:
    - [0.992626326, 0.11899858, -0.023071947]
    - [0.082947997, -0.805637685, -0.586572715]
    - [-0.08838895, 0.580333748, -0.809567869]
    t_mm: [-144.661236, 33.608793, 1283.664163]
    rvec: [2.512022061, 0.140609173, -0.077606785]
  camera_position_mm: [254.268, -700.663, 1055.59]
  homography_px_to_mm:
  - [3.840879617, 0.862848041, -1229.25016]
  - [0.3989632844, -4.598139305, 1056.64428]
  - [8.410257375e-05, 0.002138192938, 1.0]
