# Tests of calibration/.
set(_calib_link mvcap::calibration opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d
    opencv_aruco Eigen3::Eigen)
mvcap_add_test(NAME calibration/board SRCS board_test.cc LINK ${_calib_link})
mvcap_add_test(NAME calibration/intrinsics_real SRCS intrinsics_real_test.cc LINK ${_calib_link}
  LABELS slow)
# About 250 s on 2 quiet cores (ten ring calibrations of 8 cameras, up to 240 frames); under a
# load of 25-40 on 2 cores it ran over 45 min, hence the label and the longer timeout.
mvcap_add_test(NAME calibration/rig_calibrator SRCS rig_calibrator_test.cc
  LINK ${_calib_link} mvcap::test_support LABELS slow TIMEOUT 3600)
mvcap_add_test(NAME calibration/intrinsics SRCS intrinsics_test.cc LINK ${_calib_link}
  mvcap::test_support)
mvcap_add_test(NAME calibration/rig_convert SRCS rig_convert_test.cc LINK ${_calib_link})
mvcap_add_test(NAME calibration/charuco_real SRCS charuco_real_test.cc LINK ${_calib_link}
  mvcap::capture LABELS slow)
mvcap_add_test(NAME calibration/camera SRCS camera_test.cc LINK ${_calib_link})
mvcap_add_test(NAME calibration/rig SRCS rig_test.cc LINK ${_calib_link})
# About 30 s on 2 cores (detection of the 8 x 120 fixture frames, three bundle adjustments).
mvcap_add_test(NAME calibration/fixture_calibration SRCS fixture_calibration_test.cc
  LINK ${_calib_link} mvcap::capture nlohmann_json::nlohmann_json LABELS slow)
mvcap_add_test(NAME calibration/reader_validation SRCS reader_validation_test.cc LINK ${_calib_link})
mvcap_add_test(NAME calibration/uncertainty SRCS uncertainty_test.cc LINK ${_calib_link} Ceres::ceres)
# About 10 s on 2 cores (three-camera ring calibrations, each with its two halves).
mvcap_add_test(NAME calibration/cross_validation SRCS cross_validation_test.cc
  LINK ${_calib_link} mvcap::test_support)
