mvcap_add_test(NAME capture/take SRCS take_test.cc LINK mvcap::capture opencv_imgproc opencv_videoio)
# Frame sources, synchronizer, recorder (quick tests need no camera and no root).
foreach(name frame_id_tracker synchronizer video_writer recorder v4l2_format capture_session source_spec)
  mvcap_add_test(NAME capture/${name} SRCS ${name}_test.cc
    LINK mvcap::capture opencv_imgproc opencv_imgcodecs opencv_videoio nlohmann_json::nlohmann_json)
endforeach()
if(MVCAP_WITH_ARAVIS)
  # Fake GigE Vision cameras on 127.0.0.2.. (root for the loopback aliases): not in the quick set.
  mvcap_add_test(NAME capture/aravis_fake_camera SRCS aravis_fake_camera_test.cc
    LINK mvcap::capture mvcap::test_support nlohmann_json::nlohmann_json LABELS hardware TIMEOUT 300)
  # Defines setsockopt to widen Aravis's packet-socket filter window: an executable of its own.
  mvcap_add_test(NAME capture/aravis_packet_socket SRCS aravis_packet_socket_test.cc
    LINK mvcap::capture mvcap::test_support ${CMAKE_DL_LIBS} LABELS hardware TIMEOUT 120)
endif()
mvcap_add_test(NAME capture/take_validation SRCS take_validation_test.cc LINK mvcap::capture)
