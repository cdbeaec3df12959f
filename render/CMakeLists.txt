# render/: CPU rasterizer and the synthetic studio's image formation.
mvcap_add_library(NAME render
  SRCS
    body_appearance.cc
    floor_shadow.cc
    lighting.cc
    mesh_normals.cc
    internal/pixel_rays.cc
    planar_texture.cc
    primitives.cc
    procedural.cc
    rasterizer.cc
    room.cc
    scene.cc
    sensor_noise.cc
  PUBLIC_LINK mvcap::calibration mvcap::deform opencv_core
  PRIVATE_LINK opencv_imgproc)
