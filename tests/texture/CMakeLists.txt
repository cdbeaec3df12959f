# Tests of texture/.
mvcap_add_test(NAME texture/atlas_test SRCS atlas_test.cc
  LINK mvcap::texture mvcap::deform)
mvcap_add_test(NAME texture/texturing_test SRCS texturing_test.cc
  LINK mvcap::texture mvcap::deform opencv_imgproc opencv_imgcodecs)
mvcap_add_test(NAME texture/textured_mesh_io_test SRCS textured_mesh_io_test.cc
  LINK mvcap::texture TinyGLTF::TinyGLTF opencv_imgcodecs)
mvcap_add_test(NAME texture/fusion_chunk_test SRCS fusion_chunk_test.cc LINK mvcap::texture)
# The textured .glb in Blender against `mvcap texture --render` (starts Blender: slow).
mvcap_add_test(NAME texture/blender_texture SRCS blender_texture_test.cc
  LINK mvcap::texture mvcap::deform mvcap::render mvcap::calibration mvcap::studio
       nlohmann_json::nlohmann_json opencv_imgproc opencv_imgcodecs
  LABELS slow TIMEOUT 900)
if(MVCAP_BUILD_TESTS)
  target_compile_definitions(texture_blender_texture PRIVATE MVCAP_BINARY="$<TARGET_FILE:mvcap>"
                             MVCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(texture_blender_texture mvcap)
endif()
mvcap_add_test(NAME texture/take_texturing SRCS take_texturing_test.cc
  LINK mvcap::texture mvcap::deform mvcap::studio)
mvcap_add_test(NAME texture/seam_levelling SRCS seam_levelling_test.cc LINK mvcap::texture opencv_core)
mvcap_add_test(NAME texture/mesh_uvs SRCS mesh_uvs_test.cc LINK mvcap::texture opencv_core)
mvcap_add_test(NAME texture/vertex_colours SRCS vertex_colours_test.cc LINK mvcap::texture mvcap::deform opencv_core)
mvcap_add_test(NAME texture/dynamic_frames SRCS dynamic_frames_test.cc LINK mvcap::texture)
