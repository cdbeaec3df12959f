mvcap_add_library(NAME calibration
  SRCS camera.cc rig.cc rigid3.cc
  PUBLIC_LINK Eigen3::Eigen mvcap::capture
  PRIVATE_LINK opencv_core opencv_calib3d)
