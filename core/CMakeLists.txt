# The base library every module depends on: checked and atomic outputs (atomic files, staged
# output folders), the output-versus-input path check, the checked opening of YAML and glTF
# files, the steady clock, the glb buffer builder and the heap settings for reused buffers. It
# uses no other mvcap module.
mvcap_add_library(NAME core
  SRCS atomic_file.cc staged_output.cc output_paths.cc clock.cc glb_buffer.cc gltf_file.cc yaml_file.cc
       memory_reuse.cc
  PUBLIC_LINK TinyGLTF::TinyGLTF opencv_core
  PRIVATE_LINK spdlog::spdlog)
