truth_version: 1
seed: 111
views:
- {image: bowl/view_1.jpg, label: bowl, x_mm: 100.94, y_mm: 38.21, yaw_rad: 4.0644, counter_x_mm: 99.06,
  counter_y_mm: 38.21}
- {image: bowl/view_2.jpg, label: bowl, x_mm: 50.47, y_mm: -15.62, yaw_rad: 5.3034, counter_x_mm: 149.53,
  counter_y_mm: -15.62}
- {image: bowl/view_3.jpg, label: bowl, x_mm: 111.11, y_mm: -10.82, yaw_rad: 6.8074, counter_x_mm: 88.89,
  counter_y_mm: -10.82}
- {image: bowl/view_4.jpg, label: bowl, x_mm: 125.23, y_mm: 19.82, yaw_rad: 8.0275, counter_x_mm: 74.77,
  counter_y_mm: 19.82}
- {image: bowl/view_5.jpg, label: bowl, x_mm: 61.64, y_mm: 64.18, yaw_rad: 8.9912, counter_x_mm: 138.36,
  counter_y_mm: 64.18}
- {image: cereal/view_1.jpg, label: cereal, x_mm: 77.57, y_mm: 87.13, yaw_rad: 3.6332, counter_x_mm: 122.43,
  counter_y_mm: 87.13}
- {image: cereal/view_2.jpg, label: cereal, x_mm: 179.02, y_mm: 50.76, yaw_rad: 4.9812, counter_x_mm: 20.98,
  counter_y_mm: 50.76}
- {image: cereal/view_3.jpg, label: cereal, x_mm: 192.45, y_mm: 7.6, yaw_rad: 6.1343, counter_x_mm: 7.55,
  counter_y_mm: 7.6}
- {image: cereal/view_4.jpg, label: cereal, x_mm: 155.2, y_mm: -9.84, yaw_rad: 7.4042, counter_x_mm: 44.8,
  counter_y_mm: -9.84}
- {image: cereal/view_5.jpg, label: cereal, x_mm: 144.57, y_mm: 7.86, yaw_rad: 8.6932, counter_x_mm: 55.43,
  counter_y_mm: 7.86}
- {image: chocolate/view_1.jpg, label: chocolate, x_mm: 61.83, y_mm: -19.26, yaw_rad: 2.1568, counter_x_mm: 138.17,
  counter_y_mm: -19.26}
- {image: chocolate/view_2.jpg, label: chocolate, x_mm: 133.46, y_mm: 74.37, yaw_rad: 3.0959, counter_x_mm: 66.54,
  counter_y_mm: 74.37}
- {image: chocolate/view_3.jpg, label: chocolate, x_mm: 73.21, y_mm: -34.14, yaw_rad: 4.4943, counter_x_mm: 126.79,
  counter_y_mm: -34.14}
- {image: chocolate/view_4.jpg, label: chocolate, x_mm: 42.37, y_mm: 6.89, yaw_rad: 5.6332, counter_x_mm: 157.63,
  counter_y_mm: 6.89}
- {image: chocolate/view_5.jpg, label: chocolate, x_mm: 81.2, y_mm: -29.64, yaw_rad: 7.1784, counter_x_mm: 118.8,
  counter_y_mm: -29.64}
- {image: coffee/view_1.jpg, label: coffee, x_mm: 85.37, y_mm: 43.19, yaw_rad: 4.0633, counter_x_mm: 114.63,
  counter_y_mm: 43.19}
- {image: coffee/view_2.jpg, label: coffee, x_mm: 149.22, y_mm: 103.43, yaw_rad: 5.3708, counter_x_mm: 50.78,
  counter_y_mm: 103.43}
- {image: coffee/view_3.jpg, label: coffee, x_mm: 136.93, y_mm: 4.54, yaw_rad: 6.3818, counter_x_mm: 63.07,
  counter_y_mm: 4.54}
- {image: coffee/view_4.jpg, label: coffee, x_mm: 176.48, y_mm: 93.33, yaw_rad: 7.6549, counter_x_mm: 23.52,
  counter_y_mm: 93.33}
- {image: coffee/view_5.jpg, label: coffee, x_mm: 140.37, y_mm: 32.81, yaw_rad: 8.9355, counter_x_mm: 59.63,
  counter_y_mm: 32.81}
- {image: cup/view_1.jpg, label: cup, x_mm: 99.83, y_mm: -19.58, yaw_rad: 2.0518, counter_x_mm: 100.17,
  counter_y_mm: -19.58}
- {image: cup/view_2.jpg, label: cup, x_mm: 104.1, y_mm: 93.14, yaw_rad: 3.3691, counter_x_mm: 95.9, counter_y_mm: 93.14}
- {image: cup/view_3.jpg, label: cup, x_mm: 135.51, y_mm: 52.95, yaw_rad: 4.7158, counter_x_mm: 64.49,
  counter_y_mm: 52.95}
- {image: cup/view_4.jpg, label: cup, x_mm: 57.4, y_mm: 71.68, yaw_rad: 6.0104, counter_x_mm: 142.6, counter_y_mm: 71.68}
- {image: cup/view_5.jpg, label: cup, x_mm: 195.32, y_mm: 97.19, yaw_rad: 7.3747, counter_x_mm: 4.68,
  counter_y_mm: 97.19}
- {image: glass/view_1.jpg, label: glass, x_mm: 51.83, y_mm: 58.92, yaw_rad: 3.4115, counter_x_mm: 148.17,
  counter_y_mm: 58.92}
- {image: glass/view_2.jpg, label: glass, x_mm: 81.46, y_mm: -22.11, yaw_rad: 4.7006, counter_x_mm: 118.54,
  counter_y_mm: -22.11}
- {image: glass/view_3.jpg, label: glass, x_mm: 109.94, y_mm: 65.25, yaw_rad: 5.7849, counter_x_mm: 90.06,
  counter_y_mm: 65.25}
- {image: glass/view_4.jpg, label: glass, x_mm: 35.45, y_mm: 2.53, yaw_rad: 7.0284, counter_x_mm: 164.55,
  counter_y_mm: 2.53}
- {image: glass/view_5.jpg, label: glass, x_mm: 97.84, y_mm: 24.78, yaw_rad: 8.3374, counter_x_mm: 102.16,
  counter_y_mm: 24.78}
- {image: juice/view_1.jpg, label: juice, x_mm: 149.3, y_mm: 9.5, yaw_rad: 3.9427, counter_x_mm: 50.7,
  counter_y_mm: 9.5}
- {image: juice/view_2.jpg, label: juice, x_mm: 48.61, y_mm: -0.18, yaw_rad: 5.2917, counter_x_mm: 151.39,
  counter_y_mm: -0.18}
- {image: juice/view_3.jpg, label: juice, x_mm: 118.56, y_mm: 14.85, yaw_rad: 6.308, counter_x_mm: 81.44,
  counter_y_mm: 14.85}
- {image: juice/view_4.jpg, label: juice, x_mm: 87.74, y_mm: 55.04, yaw_rad: 7.5175, counter_x_mm: 112.26,
  counter_y_mm: 55.04}
- {image: juice/view_5.jpg, label: juice, x_mm: 156.43, y_mm: 101.54, yaw_rad: 8.8538, counter_x_mm: 43.57,
  counter_y_mm: 101.54}
- {image: milk/view_1.jpg, label: milk, x_mm: 102.91, y_mm: 6.42, yaw_rad: 2.1742, counter_x_mm: 97.09,
  counter_y_mm: 6.42}
- {image: milk/view_2.jpg, label: milk, x_mm: 94.1, y_mm: -5.8, yaw_rad: 3.4393, counter_x_mm: 105.9,
  counter_y_mm: -5.8}
- {image: milk/view_3.jpg, label: milk, x_mm: 143.18, y_mm: -9.75, yaw_rad: 4.6496, counter_x_mm: 56.82,
  counter_y_mm: -9.75}
- {image: milk/view_4.jpg, label: milk, x_mm: 195.55, y_mm: 82.22, yaw_rad: 6.0724, counter_x_mm: 4.45,
  counter_y_mm: 82.22}
- {image: milk/view_5.jpg, label: milk, x_mm: 136.31, y_mm: -29.07, yaw_rad: 7.1857, counter_x_mm: 63.69,
  counter_y_mm: -29.07}
- {image: plate/view_1.jpg, label: plate, x_mm: 27.3, y_mm: -11.65, yaw_rad: 2.2686, counter_x_mm: 172.7,
  counter_y_mm: -11.65}
- {image: plate/view_2.jpg, label: plate, x_mm: 203.43, y_mm: 20.03, yaw_rad: 3.3951, counter_x_mm: -3.43,
  counter_y_mm: 20.03}
- {image: plate/view_3.jpg, label: plate, x_mm: 97.66, y_mm: 0.02, yaw_rad: 4.6912, counter_x_mm: 102.34,
  counter_y_mm: 0.02}
- {image: plate/view_4.jpg, label: plate, x_mm: 142.95, y_mm: -26.49, yaw_rad: 5.7604, counter_x_mm: 57.05,
  counter_y_mm: -26.49}
- {image: plate/view_5.jpg, label: plate, x_mm: 44.89, y_mm: 22.01, yaw_rad: 7.2609, counter_x_mm: 155.11,
  counter_y_mm: 22.01}
- {image: spoon/view_1.jpg, label: spoon, x_mm: 201.13, y_mm: -30.48, yaw_rad: 5.706, counter_x_mm: -1.13,
  counter_y_mm: -30.48}
- {image: spoon/view_2.jpg, label: spoon, x_mm: 81.58, y_mm: 75.68, yaw_rad: 7.0918, counter_x_mm: 118.42,
  counter_y_mm: 75.68}
- {image: spoon/view_3.jpg, label: spoon, x_mm: 198.06, y_mm: 41.37, yaw_rad: 8.323, counter_x_mm: 1.94,
  counter_y_mm: 41.37}
- {image: spoon/view_4.jpg, label: spoon, x_mm: 88.35, y_mm: 22.45, yaw_rad: 9.6241, counter_x_mm: 111.65,
  counter_y_mm: 22.45}
- {image: spoon/view_5.jpg, label: spoon, x_mm: 133.69, y_mm: 18.83, yaw_rad: 10.7146, counter_x_mm: 66.31,
  counter_y_mm: 18.83}
- {image: sugar/view_1.jpg, label: sugar, x_mm: 44.96, y_mm: 82.32, yaw_rad: 4.3374, counter_x_mm: 155.04,
  counter_y_mm: 82.32}
- {image: sugar/view_2.jpg, label: sugar, x_mm: 119.28, y_mm: 87.99, yaw_rad: 5.6175, counter_x_mm: 80.72,
  counter_y_mm: 87.99}
- {image: sugar/view_3.jpg, label: sugar, x_mm: 45.77, y_mm: 91.05, yaw_rad: 6.7955, counter_x_mm: 154.23,
  counter_y_mm: 91.05}
- {image: sugar/view_4.jpg, label: sugar, x_mm: 56.58, y_mm: 7.02, yaw_rad: 7.892, counter_x_mm: 143.42,
  counter_y_mm: 7.02}
- {image: sugar/view_5.jpg, label: sugar, x_mm: 159.06, y_mm: 97.51, yaw_rad: 9.2495, counter_x_mm: 40.94,
  counter_y_mm: 97.51}
camera:
  image_width: 640
  image_height: 480
  camera_matrix:
  - [439.834639, 0.0, 319.509429]
  - [0.0, 439.937539, 230.320953]
  - [0.0, 0.0, 1.0]
  distortion_model: plumb_bob
  distortion_coefficients: [-0.20678803, 0.05872237, -0.00145103, 0.00182987, 0.0]
  counter_to_camera:
    R:
    - [0.985802759, 0.167540653, 0.011092798]
    - [0.165834121, -0.961152741, -0.220645537]
    - [-0.026305224, 0.219352543, -0.975290981]
    t_mm: [-118.082846, 31.272135, 745.905654]
    rvec: [2.908455573, 0.247206728, -0.01128044]
  camera_position_mm: [130.842, -113.775, 735.685]
  homography_px_to_mm:
  - [1.896206571, 0.3951652588, -572.1276745]
  - [0.3262196822, -1.917818907, 395.571108]
  - [-2.906128709e-05, 0.0005779194232, 1.0]
