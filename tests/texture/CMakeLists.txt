# Tests of texture/.
mvcap_add_test(NAME texture/atlas_test SRCS atlas_test.cc
  LINK mvcap::texture mvcap::deform)
mvcap_add_test(NAME texture/texturing_test SRCS texturing_test.cc
  LINK mvcap::texture mvcap::deform opencv_imgproc opencv_imgcodecs)
mvcap_add_test(NAME texture/textured_mesh_io_test SRCS textured_mesh_io_test.cc
  LINK mvcap::texture TinyGLTF::TinyGLTF opencv_imgcodecs)
mvcap_add_test(NAME texture/fusion_chunk_test SRCS fusion_chunk_test.cc LINK mvcap::texture)
