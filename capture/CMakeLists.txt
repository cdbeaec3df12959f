mvcap_add_library(NAME capture
  SRCS take.cc take_reader.cc
  PUBLIC_LINK opencv_core
  PRIVATE_LINK opencv_videoio opencv_imgcodecs nlohmann_json::nlohmann_json)
