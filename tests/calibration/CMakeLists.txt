mvcap_add_test(NAME calibration/camera SRCS camera_test.cc
  LINK mvcap::calibration opencv_core opencv_calib3d)
mvcap_add_test(NAME calibration/rig SRCS rig_test.cc LINK mvcap::calibration opencv_core)
