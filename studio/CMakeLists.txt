# The synthetic studio.
mvcap_add_library(NAME studio
  SRCS body_generator.cc motion.cc ring_rig.cc board_path.cc take_writer.cc fixtures.cc
       bvh_retarget.cc suite_take.cc makehuman_body.cc fixture_poses.cc
  PUBLIC_LINK mvcap::deform mvcap::calibration mvcap::capture mvcap::render Eigen3::Eigen opencv_core
  PRIVATE_LINK OpenMeshTools OpenMeshCore opencv_imgcodecs opencv_imgproc opencv_videoio nlohmann_json::nlohmann_json Threads::Threads)
