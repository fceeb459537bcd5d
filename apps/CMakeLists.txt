# Command-line tools, PCL-tools style: one small main() per tool.
# What the tools share: option parsing, help lines, progress, the support/surface option block.
add_library(pss_tools STATIC tool_support.cpp support_options.cpp camera_options.cpp)
target_link_libraries(pss_tools PUBLIC pss::surface pss::io)
target_compile_options(pss_tools PRIVATE -Wall -Wextra -Wno-unused-parameter)

add_executable(pss_project pss_project.cpp)
target_link_libraries(pss_project PRIVATE pss_tools pss::surface pss::io)
target_compile_options(pss_project PRIVATE -Wall -Wextra -Wno-unused-parameter)
install(TARGETS pss_project RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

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
