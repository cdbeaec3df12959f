find_package(toml11 REQUIRED)   # Debian libtoml11-dev (camera_array.toml)
find_package(pugixml REQUIRED)  # Debian libpugixml-dev (Qualisys .qca.txt)
mvcap_add_library(NAME calibration
  SRCS camera.cc rig.cc rigid3.cc
       board.cc board_image.cc board_detector.cc intrinsics.cc rig_calibrator.cc
       calibration_report.cc rig_convert.cc rig_comparison.cc uncertainty.cc intrinsics_prior.cc
       relative_pose.cc cross_validation.cc
  PUBLIC_LINK Eigen3::Eigen mvcap::capture opencv_core
  PRIVATE_LINK opencv_calib3d opencv_imgproc opencv_imgcodecs opencv_aruco Ceres::ceres
       nlohmann_json::nlohmann_json Threads::Threads toml11::toml11 pugixml::pugixml)
