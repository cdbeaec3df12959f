# The base library every module depends on: checked and atomic outputs (atomic files, staged
# output folders), the output-versus-input path check, and the steady clock.
mvcap_add_library(NAME core
  SRCS atomic_file.cc staged_output.cc output_paths.cc clock.cc
  PRIVATE_LINK spdlog::spdlog)
