# Exports that several stages share: the Blender scene of a whole take (and Alembic/FBX through
# Blender's exporters). Sits above calibration/, capture/ and deform/; nothing below needs it.
mvcap_add_library(NAME export
  SRCS blender_scene.cc
  PUBLIC_LINK mvcap::calibration mvcap::capture mvcap::deform
  PRIVATE_LINK nlohmann_json::nlohmann_json)
target_compile_definitions(mvcap_export PRIVATE
  MVCAP_BLENDER_SCRIPT_SOURCE="${CMAKE_CURRENT_SOURCE_DIR}/blender_scene.py")
install(FILES blender_scene.py DESTINATION share/mvcap)
