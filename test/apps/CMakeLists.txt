# pss::io unit tests (the io module has no test directory of its own in test/CMakeLists.txt).
pss_add_test(test_cloud_io test_cloud_io.cpp LIBS pss::io)
pss_add_test(test_mesh_io test_mesh_io.cpp LIBS pss::io)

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
if(TARGET pss_mesh)
  pss_add_test(test_pss_mesh test_pss_mesh.cpp LIBS ${PCL_IO_LIBRARIES})
  target_compile_definitions(test_pss_mesh PRIVATE PSS_MESH_EXE="$<TARGET_FILE:pss_mesh>")
  add_dependencies(test_pss_mesh pss_mesh)
endif()
