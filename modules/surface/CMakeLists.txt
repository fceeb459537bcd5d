pss_add_module(surface
  SOURCES
    src/support_index.cpp
    src/point_set_surface.cpp
    src/surface_neighborhood.cpp
    src/surface_evaluation.cpp
    src/surface_curvature.cpp
    src/surface_bias.cpp
    src/accumulate_generic.cpp
    src/accumulate_avx2.cpp
    src/projection.cpp
    src/cloud_samples.cpp
    src/support_setup.cpp
    src/scale_selection.cpp
    src/curvature_field.cpp
    src/pss_projection.cpp
    src/bounding_volume_hierarchy.cpp
    src/ray_volumes.cpp
    src/ray_grid.cpp
    src/ray_traversal.cpp
    src/ray_roots.cpp
    src/orient_normals.cpp
    src/marching_cubes.cpp
    src/pss_reconstruction.cpp
    src/ray_tracing.cpp
    src/distance.cpp
  DEPS pss::common
  PCL_LIBS ${PCL_SURFACE_LIBRARIES})
# The hot loop is also built for AVX2+FMA and chosen at run time (__builtin_cpu_supports).
# -fno-trapping-math lets GCC if-convert the support test so that the loops vectorise; we
# never rely on floating-point traps. -fno-math-errno does the same for sqrt (Wendland).
set_source_files_properties(src/accumulate_generic.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math;-fno-math-errno")
set_source_files_properties(src/accumulate_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma;-fno-trapping-math;-fno-math-errno")
# The volume tests of the ray traversal vectorise only without errno-setting sqrt and with
# if-conversion of the selects (same reasoning as above).
set_source_files_properties(src/ray_volumes.cpp src/ray_grid.cpp src/ray_traversal.cpp src/ray_roots.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math;-fno-math-errno")
