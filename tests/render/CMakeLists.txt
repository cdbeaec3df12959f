# Tests of render/.
mvcap_add_test(NAME render/rasterizer SRCS rasterizer_test.cc
  LINK mvcap::render opencv_imgproc)
mvcap_add_test(NAME render/planar_texture SRCS planar_texture_test.cc
  LINK mvcap::render opencv_imgproc opencv_calib3d)
mvcap_add_test(NAME render/scene SRCS scene_test.cc
  LINK mvcap::render opencv_imgproc)
mvcap_add_test(NAME render/primitives SRCS primitives_test.cc
  LINK mvcap::render)
mvcap_add_test(NAME render/sensor_noise SRCS sensor_noise_test.cc
  LINK mvcap::render)
