# io and eval tests. Unit tests need no data; data tests read ../shared/data (skipped if absent).
raillomer_add_test(test_io
  SOURCES test_dataset_roundtrip.cc test_dataset_errors.cc test_calibration_yaml.cc test_tum.cc test_gap_bridge.cc
          test_lidar_images.cc
  DEPS raillomer::io LABELS io)
# Interoperability of our PCD / PNG files with PCL and OpenCV (own executable: only it pays for
# the PCL headers).
raillomer_add_test(test_io_interop SOURCES test_pcd_pcl.cc test_png_opencv.cc
  DEPS raillomer::io raillomer::pcl raillomer::opencv LABELS io)
raillomer_add_test(test_eval SOURCES test_eval.cc DEPS raillomer::eval LABELS eval)
raillomer_add_data_test(test_io_data SOURCES test_real_data.cc test_eval_data.cc
  DEPS raillomer::io raillomer::eval LABELS io)
raillomer_add_data_test(test_real_logs SOURCES test_real_logs.cc DEPS raillomer::io LABELS io)
raillomer_add_data_test(test_euroc_preintegration SOURCES test_euroc_preintegration.cc DEPS raillomer::io raillomer::factors LABELS io)
target_include_directories(test_euroc_preintegration PRIVATE ${PROJECT_SOURCE_DIR}/examples)
raillomer_add_data_test(test_inertial_gnss_data SOURCES test_inertial_gnss_data.cc
  DEPS raillomer::pipeline raillomer::eval LABELS pipeline)
