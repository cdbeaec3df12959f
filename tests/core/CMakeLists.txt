# Tests of core/.
mvcap_add_test(NAME core/yaml_file SRCS yaml_file_test.cc LINK mvcap::core opencv_core)
mvcap_add_test(NAME core/gltf_file SRCS gltf_file_test.cc LINK mvcap::core)
