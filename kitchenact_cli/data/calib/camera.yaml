image_width: 640
image_height: 480
camera_name: camera
camera_matrix:
  rows: 3
  cols: 3
  data: [521.3367899311834, 0.0, 322.0741601948686, 0.0, 521.4030249464844, 238.8751008614106,
    0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.12914215336004617, -0.36121242322336217, 0.002413542194475644, 0.0009663381686050878,
    0.2024827867019875]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [521.3367899311834, 0.0, 322.0741601948686, 0.0, 0.0, 521.4030249464844, 238.8751008614106,
    0.0, 0.0, 0.0, 1.0, 0.0]
calibration:
  rms: 0.08422061518746968
  per_view:
    - view: sample_videos/calibration/view_01.jpg
      error: 0.06645207668547133
      detector: classic
    - view: sample_videos/calibration/view_02.jpg
      error: 0.06910979738597661
      detector: classic
    - view: sample_videos/calibration/view_03.jpg
      error: 0.14987139831528368
      detector: classic
    - view: sample_videos/calibration/view_04.jpg
      error: 0.06574743943366694
      detector: classic
    - view: sample_videos/calibration/view_05.jpg
      error: 0.13876711412070797
      detector: classic
    - view: sample_videos/calibration/view_06.jpg
      error: 0.04843200424092149
      detector: classic
    - view: sample_videos/calibration/view_07.jpg
      error: 0.065322362986736
      detector: classic
    - view: sample_videos/calibration/view_08.jpg
      error: 0.0915140965507785
      detector: classic
    - view: sample_videos/calibration/view_09.jpg
      error: 0.05196904794193189
      detector: classic
    - view: sample_videos/calibration/view_10.jpg
      error: 0.0887230526729159
      detector: classic
    - view: sample_videos/calibration/view_11.jpg
      error: 0.10759316607392876
      detector: classic
    - view: sample_videos/calibration/view_12.jpg
      error: 0.059103413368628066
      detector: classic
    - view: sample_videos/calibration/view_13.jpg
      error: 0.08291300730797257
      detector: classic
    - view: sample_videos/calibration/view_14.jpg
      error: 0.051200897295901035
      detector: classic
    - view: sample_videos/calibration/view_15.jpg
      error: 0.04841535071317343
      detector: classic
    - view: sample_videos/calibration/view_16.jpg
      error: 0.11423867328876897
      detector: classic
    - view: sample_videos/calibration/view_17.jpg
      error: 0.051879430576425654
      detector: classic
    - view: sample_videos/calibration/view_18.jpg
      error: 0.06505259796631008
      detector: classic
  flags: 0
  flag_names: []
  board: '9x6'
  square_mm: 25.0
  views_used: 18
  coverage: 0.7296
  views_rejected: []
  outliers: []
table:
  rvec:
    rows: 3
    cols: 1
    data: [-0.08962025877405969, -0.9346002395370085, -2.886453693274889]
  tvec:
    rows: 3
    cols: 1
    data: [53.73958684034586, 50.34081890905798, 1266.2700250936996]
  homography:
    rows: 3
    cols: 3
    data: [-2.4139034334859164, -0.27493039192501106, 902.2368294427023, 0.2513973272962388,
      -2.9031352367397507, 667.1335200946348, 5.3698979627141884e-05, 0.0013509053465191483,
      0.6308169799662655]
  world_transform:
    rows: 4
    cols: 4
    data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0,
      1.0]
  source: board
  rms: 0.06252244000267632
  rms_mm: 0.19493990300702288
  max_mm: 0.5390625986582692
  points: 270
  inliers: 270
  boards: 5
