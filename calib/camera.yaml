image_width: 640
image_height: 480
camera_name: camera
camera_matrix:
  rows: 3
  cols: 3
  data: [520.8237053957529, 0.0, 321.56030891086544, 0.0, 521.1217548810032, 238.13904547885662,
    0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.134643604518661, -0.4006858373654746, 0.0015457422301552433, 0.001197584537178292,
    0.2668510253830408]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [520.8237053957529, 0.0, 321.56030891086544, 0.0, 0.0, 521.1217548810032,
    238.13904547885662, 0.0, 0.0, 0.0, 1.0, 0.0]
calibration:
  rms: 0.10067464059398559
  per_view:
    - view: sample_videos/calibration/view_01.jpg
      error: 0.04593979716838066
      detector: classic
    - view: sample_videos/calibration/view_02.jpg
      error: 0.11238785397590152
      detector: classic
    - view: sample_videos/calibration/view_03.jpg
      error: 0.09997716814991763
      detector: classic
    - view: sample_videos/calibration/view_04.jpg
      error: 0.0704150773465551
      detector: classic
    - view: sample_videos/calibration/view_05.jpg
      error: 0.12232571746592234
      detector: classic
    - view: sample_videos/calibration/view_06.jpg
      error: 0.050373634760054416
      detector: classic
    - view: sample_videos/calibration/view_07.jpg
      error: 0.10233535642823309
      detector: classic
    - view: sample_videos/calibration/view_08.jpg
      error: 0.09197911009503734
      detector: classic
    - view: sample_videos/calibration/view_09.jpg
      error: 0.13197223725974405
      detector: classic
    - view: sample_videos/calibration/view_10.jpg
      error: 0.08712881020719541
      detector: classic
    - view: sample_videos/calibration/view_11.jpg
      error: 0.05030114155654544
      detector: classic
    - view: sample_videos/calibration/view_12.jpg
      error: 0.1672044115193839
      detector: classic
  flags: 0
  flag_names: []
  board: '9x6'
  square_mm: 25.0
  views_used: 12
  coverage: 0.3259
  views_rejected: []
  outliers: []
table:
  rvec:
    rows: 3
    cols: 1
    data: [-0.09131297086598375, -0.9369538686143888, -2.885300019949152]
  tvec:
    rows: 3
    cols: 1
    data: [55.06751022125392, 52.153837514020935, 1263.0601588162478]
  homography:
    rows: 3
    cols: 3
    data: [-2.4100179909900143, -0.274208845658722, 900.8909614531572, 0.25121469305001337,
      -2.897611625879636, 665.900169105898, 5.573905584322476e-05, 0.001354954128922821,
      0.6289875036995403]
  world_transform:
    rows: 4
    cols: 4
    data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0,
      1.0]
  source: board
  rms: 0.10633504328301305
  rms_mm: 0.29883973788569473
  max_mm: 0.6223449937309361
  points: 54
  inliers: 54
