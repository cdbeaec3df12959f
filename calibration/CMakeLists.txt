mvcap_add_library(NAME calibration
  SRCS camera.cc rig.cc rigid3.cc board.cc board_image.cc
  PUBLIC_LINK Eigen3::Eigen mvcap::capture opencv_core
  PRIVATE_LINK opencv_calib3d opencv_imgproc opencv_aruco)
