# End-to-end tests of the command-line tools.
if(TARGET pss_project)
  pss_add_test(test_pss_project test_pss_project.cpp LIBS pss::io)
  target_compile_definitions(test_pss_project PRIVATE PSS_PROJECT_EXE="$<TARGET_FILE:pss_project>")
  add_dependencies(test_pss_project pss_project)
endif()
if(TARGET pss_ellipsoids_tool AND TARGET pss_project)
  pss_add_test(test_pss_ellipsoids test_pss_ellipsoids.cpp LIBS pss::io)
  target_compile_definitions(test_pss_ellipsoids PRIVATE PSS_ELLIPSOIDS_EXE="$<TARGET_FILE:pss_ellipsoids_tool>"
                                                         PSS_PROJECT_EXE="$<TARGET_FILE:pss_project>")
  add_dependencies(test_pss_ellipsoids pss_ellipsoids_tool pss_project)
endif()
if(TARGET pss_render)
  pss_add_test(test_pss_render test_pss_render.cpp LIBS pss::io)
  target_compile_definitions(test_pss_render PRIVATE PSS_RENDER_EXE="$<TARGET_FILE:pss_render>")
  add_dependencies(test_pss_render pss_render)
endif()
if(TARGET pss_mesh)
  pss_add_test(test_pss_mesh test_pss_mesh.cpp LIBS ${PCL_IO_LIBRARIES})
  target_compile_definitions(test_pss_mesh PRIVATE PSS_MESH_EXE="$<TARGET_FILE:pss_mesh>")
  add_dependencies(test_pss_mesh pss_mesh)
endif()
if(TARGET pss_reduce AND TARGET pss_project)
  pss_add_test(test_pss_reduce test_pss_reduce.cpp LIBS pss::io)
  target_compile_definitions(test_pss_reduce PRIVATE PSS_REDUCE_EXE="$<TARGET_FILE:pss_reduce>"
                                                     PSS_PROJECT_EXE="$<TARGET_FILE:pss_project>")
  add_dependencies(test_pss_reduce pss_reduce pss_project)
endif()
if(TARGET pss_resample AND TARGET pss_project)
  pss_add_test(test_pss_resample test_pss_resample.cpp LIBS pss::io)
  target_compile_definitions(test_pss_resample PRIVATE PSS_RESAMPLE_EXE="$<TARGET_FILE:pss_resample>"
                                                       PSS_PROJECT_EXE="$<TARGET_FILE:pss_project>")
  add_dependencies(test_pss_resample pss_resample pss_project)
endif()
# The tools' shared option block (apps/tool_support.h, apps/support_options.h).
if(TARGET pss_tools)
  pss_add_test(test_support_options test_support_options.cpp LIBS pss_tools)
  target_include_directories(test_support_options PRIVATE ${PROJECT_SOURCE_DIR}/apps)
endif()
if(TARGET pss_distance)
  pss_add_test(test_pss_distance test_pss_distance.cpp LIBS pss::io)
  target_compile_definitions(test_pss_distance PRIVATE PSS_DISTANCE_EXE="$<TARGET_FILE:pss_distance>")
  add_dependencies(test_pss_distance pss_distance)
endif()
if(TARGET pss_complex)
  pss_add_test(test_pss_complex test_pss_complex.cpp LIBS pss::io pss::surface)
  target_compile_definitions(test_pss_complex PRIVATE PSS_COMPLEX_EXE="$<TARGET_FILE:pss_complex>"
                             PSS_RENDER_EXE="$<TARGET_FILE:pss_render>" PSS_MESH_EXE="$<TARGET_FILE:pss_mesh>")
  add_dependencies(test_pss_complex pss_complex pss_render pss_mesh)
endif()
# pss_viewer offscreen (-screenshot), under xvfb-run -a when DISPLAY is not set.
if(TARGET pss_viewer)
  pss_add_test(test_pss_viewer test_pss_viewer.cpp LIBS pss::io)
  target_compile_definitions(test_pss_viewer PRIVATE PSS_VIEWER_EXE="$<TARGET_FILE:pss_viewer>")
  add_dependencies(test_pss_viewer pss_viewer)
endif()
# pss_tiles against pss_project, on 1 rank and under mpirun (--oversubscribe --allow-run-as-root).
if(TARGET pss_tiles_tool AND TARGET pss_project AND MPIEXEC_EXECUTABLE)
  pss_add_test(test_pss_tiles test_pss_tiles.cpp LIBS pss::io)
  target_compile_definitions(test_pss_tiles PRIVATE PSS_TILES_EXE="$<TARGET_FILE:pss_tiles_tool>"
                                                    PSS_PROJECT_EXE="$<TARGET_FILE:pss_project>"
                                                    PSS_MPIRUN_EXE="${MPIEXEC_EXECUTABLE}")
  add_dependencies(test_pss_tiles pss_tiles_tool pss_project)
endif()

# pss_tiles ellipsoids against pss_ellipsoids, on 1 rank and under mpirun.
if(TARGET pss_tiles_tool AND TARGET pss_ellipsoids_tool AND MPIEXEC_EXECUTABLE)
  pss_add_test(test_pss_tiles_ellipsoids test_pss_tiles_ellipsoids.cpp LIBS pss::io)
  target_compile_definitions(test_pss_tiles_ellipsoids PRIVATE PSS_TILES_EXE="$<TARGET_FILE:pss_tiles_tool>"
                                                               PSS_ELLIPSOIDS_EXE="$<TARGET_FILE:pss_ellipsoids_tool>"
                                                               PSS_MPIRUN_EXE="${MPIEXEC_EXECUTABLE}")
  add_dependencies(test_pss_tiles_ellipsoids pss_tiles_tool pss_ellipsoids_tool)
endif()

# pss_tiles reduce / resample against pss_reduce / pss_resample (closeness, measured), 1 to 3 ranks.
if(TARGET pss_tiles_tool AND TARGET pss_reduce AND TARGET pss_resample AND TARGET pss_project AND MPIEXEC_EXECUTABLE)
  pss_add_test(test_pss_tiles_reduce test_pss_tiles_reduce.cpp LIBS pss::io)
  target_compile_definitions(test_pss_tiles_reduce PRIVATE PSS_TILES_EXE="$<TARGET_FILE:pss_tiles_tool>"
                                                           PSS_REDUCE_EXE="$<TARGET_FILE:pss_reduce>"
                                                           PSS_RESAMPLE_EXE="$<TARGET_FILE:pss_resample>"
                                                           PSS_PROJECT_EXE="$<TARGET_FILE:pss_project>"
                                                           PSS_MPIRUN_EXE="${MPIEXEC_EXECUTABLE}")
  add_dependencies(test_pss_tiles_reduce pss_tiles_tool pss_reduce pss_resample pss_project)
endif()

# pss_tiles mesh against pss_mesh, on 1 rank and under mpirun.
if(TARGET pss_tiles_tool AND TARGET pss_mesh AND MPIEXEC_EXECUTABLE)
  pss_add_test(test_pss_tiles_mesh test_pss_tiles_mesh.cpp LIBS pss::io)
  target_compile_definitions(test_pss_tiles_mesh PRIVATE PSS_TILES_EXE="$<TARGET_FILE:pss_tiles_tool>"
                                                         PSS_MESH_EXE="$<TARGET_FILE:pss_mesh>"
                                                         PSS_MPIRUN_EXE="${MPIEXEC_EXECUTABLE}")
  add_dependencies(test_pss_tiles_mesh pss_tiles_tool pss_mesh)
endif()
