image_width: 640
image_height: 480
camera_name: camera
camera_matrix:
  rows: 3
  cols: 3
  data: [521.1054734427305, 0.0, 321.5074290374348, 0.0, 521.3965670050502, 238.18668887209913,
    0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.1328074898710708, -0.38560693665068285, 0.0015831339724673846, 0.0011858877017337048,
    0.22991443257702576]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [521.1054734427305, 0.0, 321.5074290374348, 0.0, 0.0, 521.3965670050502, 238.18668887209913,
    0.0, 0.0, 0.0, 1.0, 0.0]
calibration:
  rms: 0.10055281966979854
  per_view:
    - view: sample_videos/calibration/view_01.jpg
      error: 0.044536126565342955
      detector: classic
    - view: sample_videos/calibration/view_02.jpg
      error: 0.11186628219704532
      detector: classic
    - view: sample_videos/calibration/view_03.jpg
      error: 0.09637820658375726
      detector: classic
    - view: sample_videos/calibration/view_04.jpg
      error: 0.07015372030804887
      detector: classic
    - view: sample_videos/calibration/view_05.jpg
      error: 0.12229085511211583
      detector: classic
    - view: sample_videos/calibration/view_06.jpg
      error: 0.050950102784495896
      detector: classic
    - view: sample_videos/calibration/view_07.jpg
      error: 0.1003399269158837
      detector: classic
    - view: sample_videos/calibration/view_08.jpg
      error: 0.09224334270859275
      detector: classic
    - view: sample_videos/calibration/view_09.jpg
      error: 0.13701754189014634
      detector: classic
    - view: sample_videos/calibration/view_10.jpg
      error: 0.0840163478492069
      detector: classic
    - view: sample_videos/calibration/view_11.jpg
      error: 0.052788988849502956
      detector: classic
    - view: sample_videos/calibration/view_12.jpg
      error: 0.16695947838483702
      detector: classic
  flags: 0
  flag_names: []
  board: '9x6'
  square_mm: 25.0
  views_used: 12
  coverage: 0.3264
  views_rejected: []
  outliers: []
table:
  rvec:
    rows: 3
    cols: 1
    data: [-0.09167526619616224, -0.9373584712743974, -2.8850170009354787]
  tvec:
    rows: 3
    cols: 1
    data: [55.1979506694109, 52.021526808158434, 1263.4948076558144]
  homography:
    rows: 3
    cols: 3
    data: [-2.4095107824807993, -0.2746524640634313, 900.843686634967, 0.25135021584789363,
      -2.897904259259214, 665.9194061592548, 5.611396915161905e-05, 0.0013552333378215552,
      0.6287897184361427]
  world_transform:
    rows: 4
    cols: 4
    data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0,
      1.0]
  source: board
  rms: 0.1067806734404764
  rms_mm: 0.29823920899001705
  max_mm: 0.6305459067803373
  points: 54
  inliers: 54
