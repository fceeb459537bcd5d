# pss_add_module(<name> SOURCES ... DEPS ... PCL_LIBS ...)
# One static library per module, target pss_<name>, alias pss::<name>, exported as pss::<name>.
function(pss_add_module name)
  cmake_parse_arguments(M "" "" "SOURCES;DEPS;PCL_LIBS" ${ARGN})
  set(target pss_${name})
  add_library(${target} ${M_SOURCES})
  add_library(pss::${name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME pss_${name})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_include_directories(${target} SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
  target_compile_definitions(${target} PUBLIC ${PCL_DEFINITIONS})
  target_compile_features(${target} PUBLIC cxx_std_17)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  target_link_libraries(${target} PUBLIC ${M_DEPS} ${M_PCL_LIBS} Eigen3::Eigen OpenMP::OpenMP_CXX)
  install(TARGETS ${target} EXPORT pssTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()
