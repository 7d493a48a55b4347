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

# one run of the bound-search growth table (tools/bench/bounds_growth.sh); the robots come from the
# tests' generator (tests/random_robots.hpp, which needs GoogleTest's headers and library)
find_package(GTest REQUIRED)
find_package(CLI11 REQUIRED)
add_executable(bounds_growth bounds_growth.cpp)
target_include_directories(bounds_growth PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bounds_growth PRIVATE rcgain GTest::gtest CLI11::CLI11)
target_compile_definitions(bounds_growth PRIVATE RCGAIN_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
