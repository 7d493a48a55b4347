cmake_minimum_required(VERSION 3.22)  # gtest_discover_tests(TEST_FILTER)
project(rcgain VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(RCGAIN_BUILD_TESTS "Build the GoogleTest suite" ON)
option(RCGAIN_BUILD_BENCHMARKS "Build the Google Benchmark binaries" ON)
option(RCGAIN_BUILD_PYTHON "Build the Python module (for /usr/bin/python3)" ON)
# AddressSanitizer + UndefinedBehaviorSanitizer over everything built here (tools/run-tests-sanitized.sh);
# any UB report aborts (no recovery), so a test that triggers one fails.
option(RCGAIN_SANITIZE "Build with -fsanitize=address,undefined" OFF)
# libFuzzer targets (tools/fuzz.sh; needs clang): the library instrumented for coverage.
option(RCGAIN_FUZZ "Build the libFuzzer targets (clang)" OFF)
# MuJoCo as an independent plant (verify --plant mujoco, docs/mujoco.md): built where libmujoco-dev
# is found, in a module of its own loaded only by the commands that simulate in it.
option(RCGAIN_WITH_MUJOCO "Build the MuJoCo plant when MuJoCo is found" ON)
if(RCGAIN_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(RCGAIN_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "RCGAIN_FUZZ needs clang (CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
# The library also goes into the Python module, a shared object.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(urdfdom REQUIRED)
find_package(tinyxml2 REQUIRED)
find_package(Threads REQUIRED)
find_package(NLopt REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
# rcgain serve's HTTP server: Boost.Beast and Boost.Asio (header-only, in libboost-dev), its module only
find_package(Boost 1.74 REQUIRED)
if(RCGAIN_WITH_MUJOCO)
  # the header and the library directly: Debian's mujoco::mujoco target names an include
  # directory (/usr/include/libqhull_r) that its package does not install, which CMake refuses
  find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h)
  find_library(MUJOCO_LIBRARY mujoco)
  if(MUJOCO_INCLUDE_DIR AND MUJOCO_LIBRARY)
    set(mujoco_FOUND TRUE)
    message(STATUS "rcgain: MuJoCo found (${MUJOCO_LIBRARY}): the MuJoCo plant is built")
  else()
    message(STATUS "rcgain: MuJoCo not found (libmujoco-dev): the MuJoCo plant is left out")
  endif()
endif()

# Warnings for project code only.
# -ffp-contract=off: the interval error-free transformations need every operation rounded as written.
add_compile_options(-ffp-contract=off)
set(RCGAIN_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)

add_library(rcgain
  src/json_field.cpp
  src/io.cpp
  src/sha256.cpp
  src/robot_json.cpp
  src/robot_urdf.cpp
  src/robot_validate.cpp
  src/forward_dynamics.cpp
  src/branch_and_bound.cpp
  src/bounds.cpp
  src/bounds_json.cpp
  src/bounds_spot_check.cpp
  src/reference.cpp
  src/coordinates.cpp
  src/coordinates_json.cpp
  src/gains.cpp
  src/case.cpp
  src/l2_gain.cpp
  src/certificate.cpp
  src/contour.cpp
  src/ode.cpp
  src/rosenbrock.cpp
  src/trig_poly.cpp
  src/trig_max.cpp
  src/sum_of_squares.cpp
  src/trig_bernstein.cpp
  src/congruence.cpp
  src/search_budget.cpp
  src/hull_eigen.cpp
  src/eigen_ascent.cpp
  src/controller.cpp
  src/l2_measure.cpp
  src/l2_linearised.cpp
  src/simulate.cpp
  src/mjcf.cpp
  src/mujoco_plant.cpp
  src/batch.cpp
  src/simulate_case.cpp
  src/verify.cpp
  src/verify_mujoco.cpp
  src/gainset.cpp
  src/optimize.cpp
  src/module_loader.cpp
  src/tune.cpp
  src/tune_report.cpp
  src/tune_cuts.cpp
  src/tune_coordinates.cpp
  src/pareto.cpp
  src/design_session.cpp
  src/tune_diagnosis.cpp
)
add_library(rcgain::rcgain ALIAS rcgain)
# The branch-and-bound kernels run their inner loops over lanes of independent members; a square
# root that may set errno cannot run in a vector register (the results are the same: IEEE sqrt).
set_source_files_properties(src/hull_eigen.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
target_include_directories(rcgain PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_compile_options(rcgain PRIVATE ${RCGAIN_WARNINGS})
target_compile_definitions(rcgain PUBLIC RCGAIN_VERSION="${PROJECT_VERSION}")
target_link_libraries(rcgain
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE ${urdfdom_LIBRARIES} tinyxml2::tinyxml2 NLopt::nlopt ${CMAKE_DL_LIBS})
target_include_directories(rcgain SYSTEM PRIVATE ${urdfdom_INCLUDE_DIRS})

# Run-time modules (src/module_loader.hpp): shared objects loaded on first use, beside the
# executable in the build tree, in LIBDIR/rcgain when installed.
include(GNUInstallDirs)
file(RELATIVE_PATH RCGAIN_MODULE_DIR_FROM_BINDIR ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR}/rcgain)
set_source_files_properties(src/module_loader.cpp PROPERTIES COMPILE_DEFINITIONS
  "RCGAIN_MODULE_BUILD_DIR=\"${CMAKE_BINARY_DIR}\";RCGAIN_MODULE_INSTALL_DIR=\"${CMAKE_INSTALL_FULL_LIBDIR}/rcgain\";RCGAIN_MODULE_DIR_FROM_BINDIR=\"${RCGAIN_MODULE_DIR_FROM_BINDIR}\"")
# Ipopt, for solve_ipopt (tune, pareto): Ipopt's chain made every process start about 3 ms
# slower when linked into the library (src/ipopt_module.hpp)
add_library(rcgain_ipopt MODULE src/ipopt_module.cpp)
set_target_properties(rcgain_ipopt PROPERTIES PREFIX "" OUTPUT_NAME rcgain_ipopt
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR} CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_compile_options(rcgain_ipopt PRIVATE ${RCGAIN_WARNINGS})
target_compile_definitions(rcgain_ipopt PRIVATE RCGAIN_VERSION="${PROJECT_VERSION}")
target_include_directories(rcgain_ipopt PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(rcgain_ipopt PRIVATE PkgConfig::IPOPT)
add_dependencies(rcgain rcgain_ipopt)
# MuJoCo, for the MuJoCo plant (src/mujoco_module.hpp): loaded by the commands that use it only
if(mujoco_FOUND)
  add_library(rcgain_mujoco MODULE src/mujoco_module.cpp)
  set_target_properties(rcgain_mujoco PROPERTIES PREFIX "" OUTPUT_NAME rcgain_mujoco
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR} CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  target_compile_options(rcgain_mujoco PRIVATE ${RCGAIN_WARNINGS})
  target_compile_definitions(rcgain_mujoco PRIVATE RCGAIN_VERSION="${PROJECT_VERSION}")
  target_include_directories(rcgain_mujoco PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_include_directories(rcgain_mujoco SYSTEM PRIVATE ${MUJOCO_INCLUDE_DIR})
  target_link_libraries(rcgain_mujoco PRIVATE ${MUJOCO_LIBRARY})
  add_dependencies(rcgain rcgain_mujoco)
  set_source_files_properties(src/mujoco_plant.cpp PROPERTIES COMPILE_DEFINITIONS RCGAIN_HAVE_MUJOCO=1)
  install(TARGETS rcgain_mujoco LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/rcgain)
endif()

add_executable(rcgain_cli
  src/cli/main.cpp
  src/cli/cli_common.cpp
  src/cli/cmd_dynamics.cpp
  src/cli/cmd_bounds.cpp
  src/cli/cmd_certify.cpp
  src/cli/cmd_simulate.cpp
  src/cli/cmd_tune.cpp
  src/cli/cmd_pareto.cpp
  src/cli/cmd_serve.cpp
  src/cli/cmd_export_mjcf.cpp
)
set_target_properties(rcgain_cli PROPERTIES OUTPUT_NAME rcgain)
target_compile_options(rcgain_cli PRIVATE ${RCGAIN_WARNINGS})
target_link_libraries(rcgain_cli PRIVATE rcgain CLI11::CLI11 ${CMAKE_DL_LIBS})
# rcgain serve's HTTP transport, loaded by `rcgain serve` alone (src/cli/http_server.hpp says why)
add_library(rcgain_http MODULE src/cli/http_server.cpp)
set_target_properties(rcgain_http PROPERTIES PREFIX "" OUTPUT_NAME rcgain_http
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR} CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_compile_options(rcgain_http PRIVATE ${RCGAIN_WARNINGS})
target_link_libraries(rcgain_http PRIVATE Boost::headers Threads::Threads)
add_dependencies(rcgain_cli rcgain_http)
target_compile_definitions(rcgain_cli PRIVATE RCGAIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(rcgain_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)

# The embedding example: the controller in a 1 kHz loop against the simulated plant.
add_executable(embed_controller examples/embed_controller.cpp)
target_compile_options(embed_controller PRIVATE ${RCGAIN_WARNINGS})
target_link_libraries(embed_controller PRIVATE rcgain)

if(RCGAIN_BUILD_PYTHON)
  # Debian's numpy/matplotlib live with /usr/bin/python3, not the pyenv python3 on PATH.
  set(PYTHON_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python for the module")
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(rcgain_python NO_EXTRAS python/rcgain_module.cpp)
  set_target_properties(rcgain_python PROPERTIES OUTPUT_NAME rcgain LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
  target_link_libraries(rcgain_python PRIVATE rcgain)
endif()

if(RCGAIN_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

if(RCGAIN_BUILD_TESTS)
  enable_testing()
  if(RCGAIN_BUILD_PYTHON)
    add_test(NAME python_module COMMAND ${PYTHON_EXECUTABLE} ${PROJECT_SOURCE_DIR}/python/test_rcgain.py ${PROJECT_SOURCE_DIR}/data)
    set_tests_properties(python_module PROPERTIES ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python" LABELS "python;fast")
    # the Python family of the bad-input suite (tests/bad_inputs/python.json)
    add_test(NAME python_bad_inputs COMMAND ${PYTHON_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/python_bad_inputs.py ${PROJECT_SOURCE_DIR}/data)
    set_tests_properties(python_bad_inputs PROPERTIES ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python" TIMEOUT 600
                         LABELS "python;fast")
  endif()
  add_subdirectory(tests)
endif()
if(RCGAIN_BUILD_BENCHMARKS)
  add_subdirectory(tools/bench)
endif()

include(GNUInstallDirs)
install(TARGETS rcgain rcgain_cli EXPORT rcgainTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS rcgain_http rcgain_ipopt LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/rcgain)
install(DIRECTORY include/rcgain DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
include(CMakePackageConfigHelpers)
set(RCGAIN_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/rcgain)
install(EXPORT rcgainTargets NAMESPACE rcgain:: DESTINATION ${RCGAIN_CMAKE_DIR})
configure_package_config_file(cmake/rcgainConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/rcgainConfig.cmake
  INSTALL_DESTINATION ${RCGAIN_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/rcgainConfigVersion.cmake COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/rcgainConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/rcgainConfigVersion.cmake
  DESTINATION ${RCGAIN_CMAKE_DIR})
if(RCGAIN_BUILD_TESTS)
  add_test(NAME cmake_package COMMAND bash ${PROJECT_SOURCE_DIR}/tests/package_check.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(cmake_package PROPERTIES LABELS slow)
endif()
