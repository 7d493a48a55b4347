# libFuzzer targets (tools/fuzz.sh TARGET SECONDS). Each feeds arbitrary bytes to one reader and
# accepts only a clean result or an InputError; anything else (a crash, a sanitizer report, an
# exception of another type, a hang) is a finding.
foreach(t robot_json urdf case gainset design_api)
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE rcgain)
  target_compile_definitions(fuzz_${t} PRIVATE RCGAIN_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()
