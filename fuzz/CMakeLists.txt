# libFuzzer targets, one per parser (docs/fuzzing.md). Built only with -DMVCAP_BUILD_FUZZERS=ON
# and clang, in a build dir of their own (with -DMVCAP_SANITIZE=address,undefined).
#
# Per target: the binary <name>_fuzzer; seeds (fuzz/corpus/<name>/ and small files of testdata/
# and ../shared/data) copied into <build>/fuzz/seeds/<name>/ when the target is built; a working
# corpus <build>/fuzz/corpus/<name>/ the runs add to; the ctest smoke run `fuzz/<name>`
# (MVCAP_FUZZ_SECONDS of fuzzing, label fuzz) and, when fuzz/regressions/<name>/ holds inputs
# that once crashed, `fuzz/<name>_regressions` which replays them.
set(MVCAP_FUZZ_SECONDS 30 CACHE STRING "Seconds of fuzzing per target in the ctest smoke run")
set(MVCAP_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data")

# mvcap_add_fuzzer(NAME name SRCS x.cc LINK ... [DEFINES ...] [SEEDS files...]
#                  [PIECES file:bytes ...])
# SEEDS are paths relative to the project root (testdata/...) or to ../shared/data
# (shared:...); absent ones are skipped. PIECES are the first `bytes` bytes of large text files
# (a BVH's hierarchy and first frames), cut at configure time into the build dir.
function(mvcap_add_fuzzer)
  cmake_parse_arguments(ARG "" "NAME" "SRCS;LINK;DEFINES;SEEDS;PIECES" ${ARGN})
  set(target ${ARG_NAME}_fuzzer)
  add_executable(${target} ${ARG_SRCS})
  target_link_libraries(${target} PRIVATE ${ARG_LINK})
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${target} PRIVATE ${ARG_DEFINES})
  target_compile_options(${target} PRIVATE ${MVCAP_WARNINGS})
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)

  set(seed_dir ${CMAKE_CURRENT_BINARY_DIR}/seeds/${ARG_NAME})
  set(corpus_dir ${CMAKE_CURRENT_BINARY_DIR}/corpus/${ARG_NAME})
  set(seeds "")
  file(GLOB hand_made ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${ARG_NAME}/*)
  list(APPEND seeds ${hand_made})
  foreach(seed ${ARG_SEEDS})
    if(seed MATCHES "^shared:(.*)")
      set(seed ${MVCAP_SHARED_DATA_DIR}/${CMAKE_MATCH_1})
    else()
      set(seed ${PROJECT_SOURCE_DIR}/${seed})
    endif()
    if(EXISTS ${seed})
      list(APPEND seeds ${seed})
    endif()
  endforeach()
  foreach(piece ${ARG_PIECES})
    string(REGEX MATCH "^(shared:)?(.*):([0-9]+)$" _ ${piece})
    set(source ${CMAKE_MATCH_2})
    set(bytes ${CMAKE_MATCH_3})
    if(CMAKE_MATCH_1)
      set(source ${MVCAP_SHARED_DATA_DIR}/${source})
    else()
      set(source ${PROJECT_SOURCE_DIR}/${source})
    endif()
    if(EXISTS ${source})
      get_filename_component(piece_name ${source} NAME)
      file(READ ${source} head LIMIT ${bytes})
      set(piece_file ${CMAKE_CURRENT_BINARY_DIR}/pieces/${ARG_NAME}/${bytes}_${piece_name})
      file(WRITE ${piece_file} "${head}")
      list(APPEND seeds ${piece_file})
    endif()
  endforeach()
  set(copy_commands "")
  set(i 0)
  foreach(seed ${seeds})
    get_filename_component(seed_name ${seed} NAME)
    list(APPEND copy_commands COMMAND ${CMAKE_COMMAND} -E copy_if_different ${seed} ${seed_dir}/${i}_${seed_name})
    math(EXPR i "${i} + 1")
  endforeach()
  add_custom_command(TARGET ${target} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E make_directory ${seed_dir} ${corpus_dir}
    ${copy_commands}
    COMMENT "Seeds of ${target}")

  add_test(NAME fuzz/${ARG_NAME}
    COMMAND ${target} -max_total_time=${MVCAP_FUZZ_SECONDS} -timeout=10 -rss_limit_mb=2560
            -print_final_stats=1 ${corpus_dir} ${seed_dir})
  math(EXPR timeout "${MVCAP_FUZZ_SECONDS} * 2 + 120")
  set_tests_properties(fuzz/${ARG_NAME} PROPERTIES LABELS fuzz TIMEOUT ${timeout})
  file(GLOB regressions ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${ARG_NAME}/*)
  if(regressions)
    add_test(NAME fuzz/${ARG_NAME}_regressions COMMAND ${target} -timeout=10 ${regressions})
    set_tests_properties(fuzz/${ARG_NAME}_regressions PROPERTIES LABELS fuzz TIMEOUT 300)
  endif()
endfunction()

# The readers under test, compiled from their own sources, so the fuzz build needs neither the solvers of calibration/ and deform/ nor render/, tracking/ and texture/
# (the readers' behaviour is the same as in the module libraries: same files, same flags).
find_package(toml11 REQUIRED)
find_package(pugixml REQUIRED)
set(_root ${PROJECT_SOURCE_DIR})
# One library per module, so that a target is built as soon as its own readers are.
function(mvcap_fuzz_library name)
  cmake_parse_arguments(ARG "" "" "SRCS;LINK" ${ARGN})
  list(TRANSFORM ARG_SRCS PREPEND ${_root}/)
  add_library(${name} STATIC ${ARG_SRCS})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_LINK})
endfunction()
mvcap_fuzz_library(mvcap_fuzz_core SRCS core/atomic_file.cc core/yaml_file.cc core/glb_buffer.cc core/gltf_file.cc
  LINK)
# Private: the readers that include core/yaml_file.h or core/glb_buffer.h link OpenCV and
# tinygltf themselves, and the other fuzz libraries keep their compile flags.
target_link_libraries(mvcap_fuzz_core PRIVATE opencv_core TinyGLTF::TinyGLTF)
mvcap_fuzz_library(mvcap_fuzz_capture SRCS capture/take.cc capture/timestamps_csv.cc
  LINK mvcap_fuzz_core opencv_core opencv_videoio nlohmann_json::nlohmann_json)
mvcap_fuzz_library(mvcap_fuzz_calibration
  SRCS calibration/camera.cc calibration/rigid3.cc calibration/rig.cc calibration/rig_convert.cc
       calibration/board.cc calibration/board_image.cc
  LINK mvcap_fuzz_capture Eigen3::Eigen opencv_calib3d opencv_imgproc opencv_aruco toml11::toml11
       pugixml::pugixml)
mvcap_fuzz_library(mvcap_fuzz_deform
  SRCS deform/bvh.cc deform/trc.cc deform/markers.cc deform/point_grid.cc
       deform/mesh_io.cc deform/mesh_file_check.cc deform/obj_file.cc deform/scan_import.cc
       deform/skeleton.cc deform/joint_names.cc deform/skinned_mesh.cc
  LINK mvcap_fuzz_core Eigen3::Eigen OpenMeshCore nlohmann_json::nlohmann_json)
mvcap_fuzz_library(mvcap_fuzz_texture SRCS texture/atlas.cc texture/face_adjacency.cc LINK mvcap_fuzz_deform)
mvcap_fuzz_library(mvcap_fuzz_tracking SRCS tracking/gltf_template.cc
  LINK mvcap_fuzz_deform mvcap_fuzz_capture TinyGLTF::TinyGLTF)

mvcap_add_fuzzer(NAME take_json SRCS take_json_fuzzer.cc LINK mvcap_fuzz_capture
  SEEDS testdata/calibration/take.json testdata/performance/take.json)
mvcap_add_fuzzer(NAME timestamps_csv SRCS timestamps_csv_fuzzer.cc LINK mvcap_fuzz_capture
  SEEDS testdata/performance/timestamps/cam00.csv
        shared:calibration/caliscope_charuco_4cam/calibration/extrinsic/timestamps.csv)
mvcap_add_fuzzer(NAME rig_yaml SRCS rig_yaml_fuzzer.cc LINK mvcap_fuzz_calibration
  SEEDS testdata/rig.yaml shared:video/blender_dev/walk_makehuman/rig.yaml)
mvcap_add_fuzzer(NAME rig_easymocap SRCS rig_convert_fuzzer.cc LINK mvcap_fuzz_calibration
  DEFINES MVCAP_FUZZ_RIG_FORMAT=1)
mvcap_add_fuzzer(NAME rig_toml SRCS rig_convert_fuzzer.cc LINK mvcap_fuzz_calibration
  DEFINES MVCAP_FUZZ_RIG_FORMAT=2
  SEEDS shared:calibration/caliscope_charuco_4cam/camera_array.toml
        shared:calibration/caliscope_charuco_4cam/config.toml
        shared:video/pose2sim_single/reference_outputs/Calib_qualisys.toml)
mvcap_add_fuzzer(NAME rig_qca SRCS rig_convert_fuzzer.cc LINK mvcap_fuzz_calibration
  DEFINES MVCAP_FUZZ_RIG_FORMAT=3
  SEEDS shared:video/pose2sim_single/calibration/Calib.qca.txt)
mvcap_add_fuzzer(NAME board_yaml SRCS board_yaml_fuzzer.cc LINK mvcap_fuzz_calibration
  SEEDS testdata/board.yaml)
mvcap_add_fuzzer(NAME bvh SRCS bvh_fuzzer.cc LINK mvcap_fuzz_deform
  PIECES shared:mocap/cmu_131_01_start_walk_stop_max.bvh:6000 shared:mocap/cmu_94_01_indian_dance.bvh:6000)
mvcap_add_fuzzer(NAME trc SRCS trc_fuzzer.cc LINK mvcap_fuzz_deform
  PIECES shared:markers/markers.trc:3000
         shared:video/pose2sim_single/reference_outputs/S00_P00_T01_BalancingTrial_0-100.trc:3000)
mvcap_add_fuzzer(NAME mesh_ply SRCS mesh_fuzzer.cc LINK mvcap_fuzz_deform
  DEFINES MVCAP_FUZZ_MESH_EXT=".ply" SEEDS testdata/bodies/template.ply)
mvcap_add_fuzzer(NAME mesh_obj SRCS mesh_fuzzer.cc LINK mvcap_fuzz_deform
  DEFINES MVCAP_FUZZ_MESH_EXT=".obj" PIECES shared:body/makehuman/base.obj:4000)
mvcap_add_fuzzer(NAME obj_uvs LINK mvcap_fuzz_texture
  SRCS obj_uvs_fuzzer.cc
  PIECES shared:body/makehuman/base.obj:4000)
mvcap_add_fuzzer(NAME markers SRCS markers_fuzzer.cc LINK mvcap_fuzz_deform)
mvcap_add_fuzzer(NAME gltf_template LINK mvcap_fuzz_tracking
  SRCS gltf_template_fuzzer.cc)

# The readers' unit tests against the same instrumented reader library, so this build runs them
# under the sanitizers too (ctest -L sanitize; the full suite's sanitizer job is
# .ci/run-sanitizers).
if(MVCAP_BUILD_TESTS)
  set(_reader_tests
    ${PROJECT_SOURCE_DIR}/tests/core/yaml_file_test.cc
    ${PROJECT_SOURCE_DIR}/tests/capture/take_validation_test.cc
    ${PROJECT_SOURCE_DIR}/tests/calibration/reader_validation_test.cc
    ${PROJECT_SOURCE_DIR}/tests/calibration/rig_test.cc
    ${PROJECT_SOURCE_DIR}/tests/calibration/rig_convert_test.cc
    ${PROJECT_SOURCE_DIR}/tests/deform/reader_validation_test.cc)
  add_executable(fuzz_reader_tests ${_reader_tests})
  target_link_libraries(fuzz_reader_tests PRIVATE mvcap_fuzz_calibration mvcap_fuzz_deform GTest::gtest GTest::gtest_main)
  target_compile_definitions(fuzz_reader_tests PRIVATE
    MVCAP_TESTDATA_DIR="${PROJECT_SOURCE_DIR}/testdata"
    MVCAP_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  add_test(NAME fuzz/reader_tests_sanitized COMMAND fuzz_reader_tests)
  set_tests_properties(fuzz/reader_tests_sanitized PROPERTIES LABELS "fuzz;sanitize" TIMEOUT 600)
endif()
