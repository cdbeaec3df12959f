mvcap_add_test(NAME capture/take SRCS take_test.cc LINK mvcap::capture opencv_imgproc opencv_videoio)
