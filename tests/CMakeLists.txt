# One folder per module; tests are named <module>/<name> (ctest -R deform/).
foreach(module core capture calibration deform render studio tracking texture export pipeline apps install style)
  add_subdirectory(${module})
endforeach()
if(MVCAP_WITH_CONSOLE)
  add_subdirectory(console)
endif()
