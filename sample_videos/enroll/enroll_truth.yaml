truth_version: 1
seed: 1
views:
- {image: bowl/view_1.jpg, label: bowl, x_mm: 186.91, y_mm: 14.14, yaw_rad: 2.1733, counter_x_mm: 13.09,
  counter_y_mm: 14.14}
- {image: bowl/view_2.jpg, label: bowl, x_mm: 171.81, y_mm: 105.95, yaw_rad: 3.2813, counter_x_mm: 28.19,
  counter_y_mm: 105.95}
- {image: bowl/view_3.jpg, label: bowl, x_mm: 53.91, y_mm: 73.78, yaw_rad: 4.6455, counter_x_mm: 146.09,
  counter_y_mm: 73.78}
- {image: bowl/view_4.jpg, label: bowl, x_mm: 108.16, y_mm: -6.46, yaw_rad: 5.6958, counter_x_mm: 91.84,
  counter_y_mm: -6.46}
- {image: bowl/view_5.jpg, label: bowl, x_mm: 218.56, y_mm: 15.17, yaw_rad: 7.2559, counter_x_mm: -18.56,
  counter_y_mm: 15.17}
- {image: cereal/view_1.jpg, label: cereal, x_mm: 163.91, y_mm: 117.38, yaw_rad: 5.3194, counter_x_mm: 36.09,
  counter_y_mm: 117.38}
- {image: cereal/view_2.jpg, label: cereal, x_mm: 93.49, y_mm: 51.84, yaw_rad: 6.7139, counter_x_mm: 106.51,
  counter_y_mm: 51.84}
- {image: cereal/view_3.jpg, label: cereal, x_mm: 112.16, y_mm: 33.84, yaw_rad: 7.8305, counter_x_mm: 87.84,
  counter_y_mm: 33.84}
- {image: cereal/view_4.jpg, label: cereal, x_mm: 213.01, y_mm: 40.96, yaw_rad: 9.1233, counter_x_mm: -13.01,
  counter_y_mm: 40.96}
- {image: cereal/view_5.jpg, label: cereal, x_mm: 150.57, y_mm: 24.35, yaw_rad: 10.6251, counter_x_mm: 49.43,
  counter_y_mm: 24.35}
- {image: chocolate/view_1.jpg, label: chocolate, x_mm: 75.12, y_mm: 71.71, yaw_rad: 1.3622, counter_x_mm: 124.88,
  counter_y_mm: 71.71}
- {image: chocolate/view_2.jpg, label: chocolate, x_mm: 123.85, y_mm: 121.47, yaw_rad: 2.5558, counter_x_mm: 76.15,
  counter_y_mm: 121.47}
- {image: chocolate/view_3.jpg, label: chocolate, x_mm: 170.03, y_mm: 36.61, yaw_rad: 4.1415, counter_x_mm: 29.97,
  counter_y_mm: 36.61}
- {image: chocolate/view_4.jpg, label: chocolate, x_mm: 211.98, y_mm: 68.36, yaw_rad: 5.1746, counter_x_mm: -11.98,
  counter_y_mm: 68.36}
- {image: chocolate/view_5.jpg, label: chocolate, x_mm: 215.66, y_mm: 82.99, yaw_rad: 6.4396, counter_x_mm: -15.66,
  counter_y_mm: 82.99}
- {image: coffee/view_1.jpg, label: coffee, x_mm: 67.91, y_mm: 34.21, yaw_rad: 5.727, counter_x_mm: 132.09,
  counter_y_mm: 34.21}
- {image: coffee/view_2.jpg, label: coffee, x_mm: 164.77, y_mm: 54.05, yaw_rad: 7.1668, counter_x_mm: 35.23,
  counter_y_mm: 54.05}
- {image: coffee/view_3.jpg, label: coffee, x_mm: 59.35, y_mm: 51.55, yaw_rad: 8.2771, counter_x_mm: 140.65,
  counter_y_mm: 51.55}
- {image: coffee/view_4.jpg, label: coffee, x_mm: 75.28, y_mm: 20.96, yaw_rad: 9.8394, counter_x_mm: 124.72,
  counter_y_mm: 20.96}
- {image: coffee/view_5.jpg, label: coffee, x_mm: 49.9, y_mm: 16.85, yaw_rad: 10.8764, counter_x_mm: 150.1,
  counter_y_mm: 16.85}
- {image: cup/view_1.jpg, label: cup, x_mm: 134.24, y_mm: 99.14, yaw_rad: -0.1047, counter_x_mm: 65.76,
  counter_y_mm: 99.14}
- {image: cup/view_2.jpg, label: cup, x_mm: 187.93, y_mm: 117.97, yaw_rad: 1.1634, counter_x_mm: 12.07,
  counter_y_mm: 117.97}
- {image: cup/view_3.jpg, label: cup, x_mm: 97.43, y_mm: 32.24, yaw_rad: 2.719, counter_x_mm: 102.57,
  counter_y_mm: 32.24}
- {image: cup/view_4.jpg, label: cup, x_mm: 119.71, y_mm: 45.5, yaw_rad: 3.9825, counter_x_mm: 80.29,
  counter_y_mm: 45.5}
- {image: cup/view_5.jpg, label: cup, x_mm: 195.17, y_mm: 82.86, yaw_rad: 4.9012, counter_x_mm: 4.83,
  counter_y_mm: 82.86}
- {image: glass/view_1.jpg, label: glass, x_mm: 200.62, y_mm: 9.4, yaw_rad: 1.3359, counter_x_mm: -0.62,
  counter_y_mm: 9.4}
- {image: glass/view_2.jpg, label: glass, x_mm: 184.75, y_mm: 49.45, yaw_rad: 2.3901, counter_x_mm: 15.25,
  counter_y_mm: 49.45}
- {image: glass/view_3.jpg, label: glass, x_mm: 98.49, y_mm: 111.93, yaw_rad: 3.6225, counter_x_mm: 101.51,
  counter_y_mm: 111.93}
- {image: glass/view_4.jpg, label: glass, x_mm: 219.96, y_mm: 19.53, yaw_rad: 5.1023, counter_x_mm: -19.96,
  counter_y_mm: 19.53}
- {image: glass/view_5.jpg, label: glass, x_mm: 199.1, y_mm: 80.06, yaw_rad: 6.1363, counter_x_mm: 0.9,
  counter_y_mm: 80.06}
- {image: juice/view_1.jpg, label: juice, x_mm: 49.45, y_mm: 16.6, yaw_rad: 0.7016, counter_x_mm: 150.55,
  counter_y_mm: 16.6}
- {image: juice/view_2.jpg, label: juice, x_mm: 121.98, y_mm: 23.92, yaw_rad: 1.7226, counter_x_mm: 78.02,
  counter_y_mm: 23.92}
- {image: juice/view_3.jpg, label: juice, x_mm: 60.25, y_mm: 23.83, yaw_rad: 2.9581, counter_x_mm: 139.75,
  counter_y_mm: 23.83}
- {image: juice/view_4.jpg, label: juice, x_mm: 117.73, y_mm: 17.18, yaw_rad: 4.332, counter_x_mm: 82.27,
  counter_y_mm: 17.18}
- {image: juice/view_5.jpg, label: juice, x_mm: 148.75, y_mm: 99.69, yaw_rad: 5.6901, counter_x_mm: 51.25,
  counter_y_mm: 99.69}
- {image: milk/view_1.jpg, label: milk, x_mm: 203.1, y_mm: 122.22, yaw_rad: 6.3673, counter_x_mm: -3.1,
  counter_y_mm: 122.22}
- {image: milk/view_2.jpg, label: milk, x_mm: 101.73, y_mm: 98.03, yaw_rad: 7.3619, counter_x_mm: 98.27,
  counter_y_mm: 98.03}
- {image: milk/view_3.jpg, label: milk, x_mm: 204.47, y_mm: 86.16, yaw_rad: 8.8282, counter_x_mm: -4.47,
  counter_y_mm: 86.16}
- {image: milk/view_4.jpg, label: milk, x_mm: 208.15, y_mm: 32.09, yaw_rad: 9.9797, counter_x_mm: -8.15,
  counter_y_mm: 32.09}
- {image: milk/view_5.jpg, label: milk, x_mm: 79.5, y_mm: 20.94, yaw_rad: 11.4236, counter_x_mm: 120.5,
  counter_y_mm: 20.94}
- {image: plate/view_1.jpg, label: plate, x_mm: 166.7, y_mm: 83.6, yaw_rad: 2.9503, counter_x_mm: 33.3,
  counter_y_mm: 83.6}
- {image: plate/view_2.jpg, label: plate, x_mm: 199.27, y_mm: 49.25, yaw_rad: 4.377, counter_x_mm: 0.73,
  counter_y_mm: 49.25}
- {image: plate/view_3.jpg, label: plate, x_mm: 88.01, y_mm: 82.97, yaw_rad: 5.3827, counter_x_mm: 111.99,
  counter_y_mm: 82.97}
- {image: plate/view_4.jpg, label: plate, x_mm: 142.28, y_mm: 118.36, yaw_rad: 6.7918, counter_x_mm: 57.72,
  counter_y_mm: 118.36}
- {image: plate/view_5.jpg, label: plate, x_mm: 131.79, y_mm: 64.43, yaw_rad: 8.2265, counter_x_mm: 68.21,
  counter_y_mm: 64.43}
- {image: spoon/view_1.jpg, label: spoon, x_mm: 155.01, y_mm: -13.29, yaw_rad: 1.4791, counter_x_mm: 44.99,
  counter_y_mm: -13.29}
- {image: spoon/view_2.jpg, label: spoon, x_mm: 81.02, y_mm: 101.66, yaw_rad: 2.5941, counter_x_mm: 118.98,
  counter_y_mm: 101.66}
- {image: spoon/view_3.jpg, label: spoon, x_mm: 103.56, y_mm: 1.1, yaw_rad: 4.0562, counter_x_mm: 96.44,
  counter_y_mm: 1.1}
- {image: spoon/view_4.jpg, label: spoon, x_mm: 106.85, y_mm: 28.94, yaw_rad: 5.0697, counter_x_mm: 93.15,
  counter_y_mm: 28.94}
- {image: spoon/view_5.jpg, label: spoon, x_mm: 123.29, y_mm: 80.17, yaw_rad: 6.6826, counter_x_mm: 76.71,
  counter_y_mm: 80.17}
- {image: sugar/view_1.jpg, label: sugar, x_mm: 93.77, y_mm: 76.25, yaw_rad: 2.0536, counter_x_mm: 106.23,
  counter_y_mm: 76.25}
- {image: sugar/view_2.jpg, label: sugar, x_mm: 149.87, y_mm: 1.91, yaw_rad: 3.078, counter_x_mm: 50.13,
  counter_y_mm: 1.91}
- {image: sugar/view_3.jpg, label: sugar, x_mm: 72.26, y_mm: -0.69, yaw_rad: 4.4321, counter_x_mm: 127.74,
  counter_y_mm: -0.69}
- {image: sugar/view_4.jpg, label: sugar, x_mm: 50.05, y_mm: 27.23, yaw_rad: 5.8124, counter_x_mm: 149.95,
  counter_y_mm: 27.23}
- {image: sugar/view_5.jpg, label: sugar, x_mm: 93.9, y_mm: 39.19, yaw_rad: 6.9425, counter_x_mm: 106.1,
  counter_y_mm: 39.19}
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
