# Tests of deform/.
mvcap_add_test(NAME deform/skinned_mesh SRCS skinned_mesh_test.cc LINK mvcap::deform nlohmann_json::nlohmann_json)
