# Fuzz targets. With PSS_BUILD_FUZZERS (clang) they are libFuzzer binaries (scripts/run_fuzz.sh
# runs them for a bounded time); otherwise each is linked with a small driver that replays its
# seed corpus (corpus/<target>/) once, as a ctest test of the normal and the sanitizer build.
foreach(target load_cloud surface cell_complex)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE pss::io pss::surface pss::cellcomplex)
  if(PSS_BUILD_FUZZERS)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  else()
    target_sources(fuzz_${target} PRIVATE replay_main.cpp)
    add_test(NAME fuzz_${target}_corpus COMMAND fuzz_${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
    set_tests_properties(fuzz_${target}_corpus PROPERTIES TIMEOUT 300)
  endif()
endforeach()
