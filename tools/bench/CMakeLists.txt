find_package(benchmark REQUIRED)
find_package(orocos_kdl REQUIRED)

add_executable(bench_dynamics bench_dynamics.cpp)
target_link_libraries(bench_dynamics PRIVATE rcgain benchmark::benchmark ${orocos_kdl_LIBRARIES})
target_include_directories(bench_dynamics SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
target_compile_definitions(bench_dynamics PRIVATE RCGAIN_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

foreach(b bench_bounds bench_design bench_simulate)
  add_executable(${b} ${b}.cpp)
  target_link_libraries(${b} PRIVATE rcgain benchmark::benchmark)
  target_compile_definitions(${b} PRIVATE RCGAIN_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
endforeach()
