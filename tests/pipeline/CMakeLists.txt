# Tests of pipeline/: pipeline files, hashes, manifests, chunk merges (quick); mvcap run on the
# fixture (quick, a few frames); the batch on a one-node Slurm cluster (slow; skips when the
# cluster cannot start).
mvcap_add_test(NAME pipeline/units SRCS pipeline_units_test.cc LINK mvcap::pipeline mvcap::deform opencv_core
               opencv_videoio)
mvcap_add_test(NAME pipeline/run SRCS pipeline_run_test.cc LINK mvcap::pipeline mvcap::deform TIMEOUT 900)
mvcap_add_test(NAME pipeline/slurm SRCS pipeline_slurm_test.cc LINK mvcap::pipeline mvcap::deform
               LABELS slow TIMEOUT 1200)
if(MVCAP_BUILD_TESTS)
  foreach(t pipeline_run pipeline_slurm)
    target_compile_definitions(${t} PRIVATE MVCAP_BINARY="$<TARGET_FILE:mvcap>"
      MVCAP_SLURM_CLUSTER_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/slurm_test_cluster.sh")
    add_dependencies(${t} mvcap)
  endforeach()
endif()
