# Tracking: silhouettes, pose space, multi-view pose fitting, track outputs.
mvcap_add_library(NAME tracking
  SRCS background_model.cc silhouette.cc pose_space.cc pose_tracker.cc interpenetration.cc track_io.cc take_tracker.cc
       gltf_template.cc rig_video_fit.cc stable_background.cc hull_consistency.cc
       shape_adaptation.cc surface_refinement.cc floor_shadow.cc multi_view_silhouettes.cc
       refreshed_least_squares.cc nearest_point_grid.cc
       tracker_state_io.cc
  PUBLIC_LINK mvcap::calibration mvcap::capture mvcap::deform mvcap::render opencv_core
              Eigen3::Eigen
  PRIVATE_LINK opencv_imgproc opencv_videoio nlohmann_json::nlohmann_json Threads::Threads
               TinyGLTF::TinyGLTF Ceres::ceres)
