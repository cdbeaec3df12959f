mvcap_add_library(NAME deform
  SRCS skeleton.cc mesh_io.cc skinned_mesh.cc
  PUBLIC_LINK Eigen3::Eigen
  PRIVATE_LINK OpenMeshCore nlohmann_json::nlohmann_json)
