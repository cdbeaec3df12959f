mvcap_add_library(NAME texture
  SRCS atlas.cc face_adjacency.cc texel_map.cc camera_view.cc colour_correction.cc view_selection.cc
       frame_colours.cc static_fusion.cc take_texturing.cc vertex_colour_baseline.cc textured_render.cc
       textured_mesh_io.cc seam_metrics.cc fusion_chunk.cc frame_pipeline.cc
       seam_levelling.cc mesh_uvs.cc vertex_colours.cc dynamic_frames.cc
  PUBLIC_LINK mvcap::render mvcap::calibration mvcap::capture mvcap::deform Eigen3::Eigen opencv_core
  PRIVATE_LINK opencv_imgproc opencv_imgcodecs TinyGLTF::TinyGLTF Threads::Threads nlohmann_json::nlohmann_json)
