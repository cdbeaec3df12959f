mvcap_add_library(NAME deform
  SRCS point_grid.cc bone_rotation_regions.cc obj_file.cc limb_profile.cc trunk_landmarks.cc joint_names.cc scan_anatomy.cc scan_import.cc bvh_registration.cc internal/streamed_array.cc skeleton.cc mesh_io.cc mesh_file_check.cc laplacian.cc sparse_cholesky.cc internal/supernodal_solve.cc guided_deformation.cc low_rank_marker_edit.cc template_rotations.cc animate_sequence.cc largest_component.cc markers.cc alignment.cc bvh.cc trc.cc trc_registration.cc animation_io.cc skinned_mesh.cc
  PUBLIC_LINK mvcap::core Eigen3::Eigen
  PRIVATE_LINK OpenMeshCore nlohmann_json::nlohmann_json mvcap_cholmod TinyGLTF::TinyGLTF)
