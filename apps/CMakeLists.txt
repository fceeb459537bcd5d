# Command-line tools, PCL-tools style: one small main() per tool.
# What the tools share: option parsing, help lines, progress, the support/surface option block.
add_library(pss_tools STATIC tool_support.cpp support_options.cpp drawing.cpp camera_options.cpp projection_output.cpp
                      complex_tools.cpp)
target_link_libraries(pss_tools PUBLIC pss::surface pss::io pss::cellcomplex)
target_compile_options(pss_tools PRIVATE -Wall -Wextra -Wno-unused-parameter)

add_executable(pss_project pss_project.cpp)
target_link_libraries(pss_project PRIVATE pss_tools pss::surface pss::io)
target_compile_options(pss_project PRIVATE -Wall -Wextra -Wno-unused-parameter)
install(TARGETS pss_project RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# pss_tiles (target pss_tiles_tool; pss_tiles is the module library): tiled processing on MPI.
find_package(MPI COMPONENTS C)
if(MPI_C_FOUND AND TARGET pss_tiles)
  add_executable(pss_tiles_tool pss_tiles.cpp tiles_mesh.cpp)
  set_target_properties(pss_tiles_tool PROPERTIES OUTPUT_NAME pss_tiles)
  target_link_libraries(pss_tiles_tool PRIVATE pss_tools pss::tiles pss::ellipsoids pss::reduction pss::floaters pss::io MPI::MPI_C)
  target_compile_options(pss_tiles_tool PRIVATE -Wall -Wextra -Wno-unused-parameter)
  target_compile_definitions(pss_tiles_tool PRIVATE OMPI_SKIP_MPICXX MPICH_SKIP_MPICXX)  # the C API only
  install(TARGETS pss_tiles_tool RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
else()
  message(STATUS "pss_tiles not built (MPI not found: scripts/install_deps.sh installs OpenMPI)")
endif()

# Target pss_ellipsoids is the module library; the tool's file is still called pss_ellipsoids.
add_executable(pss_ellipsoids_tool pss_ellipsoids.cpp)
set_target_properties(pss_ellipsoids_tool PROPERTIES OUTPUT_NAME pss_ellipsoids)
target_link_libraries(pss_ellipsoids_tool PRIVATE pss_tools pss::ellipsoids pss::io)
target_compile_options(pss_ellipsoids_tool PRIVATE -Wall -Wextra -Wno-unused-parameter)
install(TARGETS pss_ellipsoids_tool RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(pss_render pss_render.cpp)
target_link_libraries(pss_render PRIVATE pss_tools pss::surface pss::io)
target_compile_options(pss_render PRIVATE -Wall -Wextra -Wno-unused-parameter)
install(TARGETS pss_render RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
add_executable(pss_mesh pss_mesh.cpp)
target_link_libraries(pss_mesh PRIVATE pss_tools pss::surface pss::io)
target_compile_options(pss_mesh PRIVATE -Wall -Wextra -Wno-unused-parameter)
install(TARGETS pss_mesh RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(pss_reduce pss_reduce.cpp)
target_link_libraries(pss_reduce PRIVATE pss_tools pss::reduction pss::io)
target_compile_options(pss_reduce PRIVATE -Wall -Wextra -Wno-unused-parameter)
install(TARGETS pss_reduce RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(pss_resample pss_resample.cpp)
target_link_libraries(pss_resample PRIVATE pss_tools pss::floaters pss::io)
target_compile_options(pss_resample PRIVATE -Wall -Wextra -Wno-unused-parameter)
install(TARGETS pss_resample RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(pss_distance pss_distance.cpp)
target_link_libraries(pss_distance PRIVATE pss_tools pss::surface pss::io)
target_compile_options(pss_distance PRIVATE -Wall -Wextra -Wno-unused-parameter)
install(TARGETS pss_distance RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(pss_complex pss_complex.cpp)
target_link_libraries(pss_complex PRIVATE pss_tools pss::cellcomplex pss::io)
target_compile_options(pss_complex PRIVATE -Wall -Wextra -Wno-unused-parameter)
install(TARGETS pss_complex RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# pss_viewer: the only target that links pcl_visualization (VTK); its headers stay in pss_viewer.cpp.
find_package(PCL 1.13 QUIET COMPONENTS visualization)
if(PCL_VISUALIZATION_FOUND)
  set(pss_viewer_default ON)
else()
  set(pss_viewer_default OFF)
endif()
option(PSS_BUILD_VIEWER "Build pss_viewer (needs PCL's visualization component, VTK)" ${pss_viewer_default})
if(PSS_BUILD_VIEWER)
  if(NOT PCL_VISUALIZATION_FOUND)
    message(FATAL_ERROR "PSS_BUILD_VIEWER is ON but PCL's visualization component was not found (libpcl-dev with VTK)")
  endif()
  add_executable(pss_viewer pss_viewer.cpp)
  target_include_directories(pss_viewer SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_link_libraries(pss_viewer PRIVATE pss_tools pss::surface pss::display pss::io ${PCL_VISUALIZATION_LIBRARIES} ${PCL_IO_LIBRARIES})
  target_compile_options(pss_viewer PRIVATE -Wall -Wextra -Wno-unused-parameter)
  find_package(X11 QUIET)
  if(X11_FOUND)  # checks the display before VTK, which aborts when it cannot open it
    target_link_libraries(pss_viewer PRIVATE X11::X11)
    target_compile_definitions(pss_viewer PRIVATE PSS_VIEWER_HAVE_X11)
  endif()
  install(TARGETS pss_viewer RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
else()
  message(STATUS "pss_viewer not built (PSS_BUILD_VIEWER is OFF)")
endif()
