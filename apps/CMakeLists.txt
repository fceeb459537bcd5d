# Command-line tools, PCL-tools style: one small main() per tool.
add_executable(pss_project pss_project.cpp)
target_link_libraries(pss_project PRIVATE pss::surface pss::io)
target_compile_options(pss_project PRIVATE -Wall -Wextra -Wno-unused-parameter)
install(TARGETS pss_project RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
