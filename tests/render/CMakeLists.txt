# Tests of render/.
mvcap_add_test(NAME render/rasterizer_test SRCS rasterizer_test.cc
  LINK mvcap::render opencv_imgproc)
mvcap_add_test(NAME render/planar_texture_test SRCS planar_texture_test.cc
  LINK mvcap::render opencv_imgproc opencv_calib3d)
mvcap_add_test(NAME render/scene_test SRCS scene_test.cc
  LINK mvcap::render opencv_imgproc)
mvcap_add_test(NAME render/primitives_test SRCS primitives_test.cc
  LINK mvcap::render)
mvcap_add_test(NAME render/sensor_noise_test SRCS sensor_noise_test.cc
  LINK mvcap::render)
