# The base library every module depends on: checked and atomic outputs (atomic files, staged
# output folders), the output-versus-input path check, the steady clock and the glb buffer
# builder. It uses no other mvcap module.
mvcap_add_library(NAME core
  SRCS atomic_file.cc staged_output.cc output_paths.cc clock.cc glb_buffer.cc
  PUBLIC_LINK TinyGLTF::TinyGLTF
  PRIVATE_LINK spdlog::spdlog)
