# Tests of deform/.
mvcap_add_test(NAME deform/guided_deformation SRCS guided_deformation_test.cc LINK mvcap::deform)
mvcap_add_test(NAME deform/sparse_cholesky SRCS sparse_cholesky_test.cc LINK mvcap::deform)
mvcap_add_test(NAME deform/studio_accuracy SRCS studio_accuracy_test.cc LINK mvcap::studio mvcap::deform)
mvcap_add_test(NAME deform/skinned_mesh SRCS skinned_mesh_test.cc LINK mvcap::deform nlohmann_json::nlohmann_json)
mvcap_add_test(NAME deform/io SRCS io_test.cc LINK mvcap::deform)
mvcap_add_test(NAME deform/blender_check SRCS blender_check_test.cc LINK mvcap::deform LABELS slow)
target_compile_definitions(deform_blender_check PRIVATE MVCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
mvcap_add_test(NAME deform/registration SRCS registration_test.cc LINK mvcap::deform)
