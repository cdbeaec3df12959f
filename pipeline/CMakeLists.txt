# Pipeline and batch reprocessing: pipeline files, stage parts with manifests, chunk merges,
# local workers and Slurm job arrays. Stages run as `mvcap <stage>` child processes.
mvcap_add_library(NAME pipeline
  SRCS content_hash.cc pipeline_spec.cc manifest.cc subprocess.cc stage_plan.cc chunk_merge.cc
       stage_runner.cc batch_plan.cc slurm_batch.cc stored_precompute.cc
  PUBLIC_LINK nlohmann_json::nlohmann_json Eigen3::Eigen
  PRIVATE_LINK mvcap::core mvcap::deform opencv_core opencv_videoio Threads::Threads)
target_compile_definitions(mvcap_pipeline PRIVATE MVCAP_VERSION="${PROJECT_VERSION}")
