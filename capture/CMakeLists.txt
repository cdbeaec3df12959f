mvcap_add_library(NAME capture
  SRCS take.cc take_reader.cc timestamps_csv.cc
  PUBLIC_LINK mvcap::core opencv_core
  PRIVATE_LINK opencv_videoio opencv_imgcodecs nlohmann_json::nlohmann_json)

# Frame sources, synchronizer, recorder. libav directly for the encoder: per-frame
# flush control that OpenCV's VideoWriter does not give.
pkg_check_modules(LIBAV REQUIRED IMPORTED_TARGET libavcodec libavformat libavutil libswscale)
target_sources(mvcap_capture PRIVATE
  frame_source.cc frame_id_tracker.cc synchronizer.cc software_trigger.cc
  take_source.cc video_writer.cc recorder.cc take_repair.cc capture_session.cc
  source_spec.cc)
target_link_libraries(mvcap_capture PRIVATE PkgConfig::LIBAV opencv_imgproc spdlog::spdlog
  Threads::Threads)
if(MVCAP_WITH_ARAVIS)
  target_sources(mvcap_capture PRIVATE aravis_source.cc)
  target_link_libraries(mvcap_capture PRIVATE PkgConfig::ARAVIS)
  target_compile_definitions(mvcap_capture PUBLIC MVCAP_WITH_ARAVIS=1)
endif()
if(MVCAP_WITH_V4L2)
  target_sources(mvcap_capture PRIVATE v4l2_source.cc v4l2_convert.cc)
  target_link_libraries(mvcap_capture PRIVATE PkgConfig::V4L2)
  target_compile_definitions(mvcap_capture PUBLIC MVCAP_WITH_V4L2=1)
endif()
target_sources(mvcap_capture PRIVATE v4l2_format.cc)
