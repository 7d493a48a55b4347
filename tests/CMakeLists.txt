find_package(GTest REQUIRED)
find_package(orocos_kdl REQUIRED)
# kdl_parser's CMake config drags in ament/catkin machinery; the library and header suffice.
find_library(KDL_PARSER_LIBRARY kdl_parser REQUIRED)
find_path(KDL_PARSER_INCLUDE_DIR kdl_parser/kdl_parser.hpp REQUIRED)
find_package(urdfdom REQUIRED)
# OpenSSL: test_sha256.cpp checks the library's own SHA-256 against it (the library does not link it);
# cpp-httplib's client (an independent HTTP implementation): test_design_session.cpp talks to a
# live rcgain serve with it
find_package(OpenSSL REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
include(GoogleTest)

add_executable(rcgain_tests
  test_dynamics_properties.cpp
  test_paper_closed_form.cpp
  test_kdl.cpp
  test_robot_loader.cpp
  test_interval.cpp
  test_branch_and_bound.cpp
  test_bounds.cpp
  test_norm_form.cpp
  test_coordinates.cpp
  test_verdicts.cpp
  test_certificate.cpp
  test_simulate.cpp
  test_trig_poly.cpp
  test_congruence.cpp
  test_hull_eigen.cpp
  test_search_budget.cpp
  test_tune.cpp
  test_real_arms.cpp
  test_case_loader.cpp
  test_soundness.cpp
  test_hardening.cpp
  test_bounds_cli.cpp
  test_controller.cpp
  test_bad_inputs.cpp
  test_batch.cpp
  test_pareto.cpp
  test_design_session.cpp
  test_sha256.cpp
  test_modules.cpp
  test_mujoco.cpp
)
target_compile_options(rcgain_tests PRIVATE ${RCGAIN_WARNINGS})
target_link_libraries(rcgain_tests PRIVATE rcgain GTest::gtest_main OpenSSL::Crypto PkgConfig::HTTPLIB mpfr ${orocos_kdl_LIBRARIES} ${KDL_PARSER_LIBRARY} ${urdfdom_LIBRARIES})
target_include_directories(rcgain_tests SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS} ${KDL_PARSER_INCLUDE_DIR})
target_compile_definitions(rcgain_tests PRIVATE
  RCGAIN_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  RCGAIN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  RCGAIN_CLI="$<TARGET_FILE:rcgain_cli>")
# test_modules.cpp reads the library's internal module headers
target_include_directories(rcgain_tests PRIVATE ${PROJECT_SOURCE_DIR}/src)
add_dependencies(rcgain_tests rcgain_cli)
# Under the sanitizers the simulations run ~12x slower: the few tests that run hundreds of them
# (the Pareto front) run a smaller instance there and keep their structural assertions.
if(RCGAIN_SANITIZE)
  target_compile_definitions(rcgain_tests PRIVATE RCGAIN_SANITIZED=1)
endif()
# NO_PRETTY_VALUES: test names without the "# GetParam() = ..." suffix (it printed addresses for
# some parameters, so names changed from build to build and ctest's cost data never matched).
#
# Labels: `ctest -L fast` runs the tests that take under 3 s each (about a minute on 2 cores),
# `-L slow` the rest, `-L browser`, `-L python`, `-L server` those families. The slow list is the
# gtest tests measured at 3 s or more in a Release build (build/Testing/Temporary/CTestCostData.txt).
set(RCGAIN_SLOW_TESTS
  BernsteinForm.EnclosureCoversDenseSamplesAndTightensLikeRSquared
  Coordinates.TheFrontIsCertifiedInTheCasesCoordinates
  Coordinates.TheSearchOverBetaTunesEachAndKeepsTheSmallestVerifiedGamma
  HalfTurnSymmetry.ReportedJointsLeaveTheSpectrumWithinTheirSlack
  Hardening.TuneOutputDirectoryIsNeverPastedIntoAShell
  HullEigen.SevenJointLargestEigenvalueIsSoundWhenStoppedEarly
  L2Resolution.AStiffLoopsSweepStopsAtTheGridInsteadOfRefusingTheCase
  MainJob.NoFeasibleGridPointHasASmallerGamma
  Pareto.CommandWritesGainSetsVerifyAndTheControllerLoad
  Pareto.PaperCaseFront
  RealArms.EveryBundledArmIsCertifiedAtItsRateInItsCoordinates
  RealArms.ProgressWithoutATerminalIsRateLimitedAndMonotone
  RealArms.Puma560TunesWithinTheControlRateCaps
  RealArms.TheRateAdviceIsFollowedBeforeItIsPrinted
  Robots/MethodAgreement.TrigonometricAndIntervalDynamicsSearchesAgree/random_n3
  SampledData.LowestPassingRateOfThePaperGainsSitsAtTheVelocityLoopLimit
  Seeds/RandomRobotBounds.CertifiedBoundIsNeverBelowSampledMaxima/n3_seed4
  Seeds/RandomRobotBounds.CertifiedBoundIsNeverBelowSampledMaxima/n4_seed5
  Seeds/RandomRobotBounds.CertifiedBoundIsNeverBelowSampledMaxima/n5_seed6
  Seeds/RandomRobotBounds.CertifiedBoundIsNeverBelowSampledMaxima/n6_seed7
  Seeds/RandomRobotBounds.CertifiedBoundIsNeverBelowSampledMaxima/n7_seed2
  Seeds/RandomRobotNormBounds.NeverBelowSampledNormsNorAboveThePapersForm/n6_seed14
  Soundness.MaxSecondsBoundsTheWholeCall
  Tune.DerivativeFreeNloptOnTheSimulatedProblem
  TuneCli.ImpossibleTorqueLimitsFailCleanly
)
list(JOIN RCGAIN_SLOW_TESTS ":" RCGAIN_SLOW_FILTER)
gtest_discover_tests(rcgain_tests DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES TEST_FILTER "-${RCGAIN_SLOW_FILTER}"
                     PROPERTIES LABELS fast)
gtest_discover_tests(rcgain_tests DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES TEST_FILTER "${RCGAIN_SLOW_FILTER}"
                     PROPERTIES LABELS slow)

# The soundness campaign: random DH and URDF robots, certified bounds against KDL and
# dense sampling. A short run here; tools/soundness-campaign.sh runs it at scale.
add_executable(rcgain_soundness soundness_campaign.cpp)
target_compile_options(rcgain_soundness PRIVATE ${RCGAIN_WARNINGS})
target_link_libraries(rcgain_soundness PRIVATE rcgain ${orocos_kdl_LIBRARIES} ${KDL_PARSER_LIBRARY} ${urdfdom_LIBRARIES})
target_include_directories(rcgain_soundness SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS} ${KDL_PARSER_INCLUDE_DIR})
target_compile_definitions(rcgain_soundness PRIVATE RCGAIN_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
# Under the sanitizers (12x slower) half the robots, the same code paths: the sanitized run looks
# for memory and undefined-behaviour faults; the Release run keeps the whole campaign's statistics.
if(RCGAIN_SANITIZE)
  set(RCGAIN_SOUNDNESS_COUNTS --small 24 --large 3)
else()
  set(RCGAIN_SOUNDNESS_COUNTS --small 48 --large 6)
endif()
add_test(NAME soundness_campaign
         COMMAND rcgain_soundness ${RCGAIN_SOUNDNESS_COUNTS} --seed 7 --tol 1e-3 --max-seconds 0.5 --samples 1000 --quiet)
set_tests_properties(soundness_campaign PROPERTIES LABELS slow)

# rcgain serve over loopback sockets: the server family of the bad-input suite
# (tests/bad_inputs/server.json), a bounded load with idle and slow clients held, and the stop on
# SIGINT/SIGTERM (tests/server_checks.py; Python's standard library only)
foreach(mode table load stop)
  add_test(NAME server_${mode} COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/server_checks.py
           $<TARGET_FILE:rcgain_cli> ${PROJECT_SOURCE_DIR}/data ${mode})
  set_tests_properties(server_${mode} PROPERTIES TIMEOUT 300 LABELS "server;slow")
endforeach()
set_tests_properties(server_table PROPERTIES LABELS "server;fast")

add_test(NAME schemas COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/schema_check.sh $<TARGET_FILE:rcgain_cli> ${PROJECT_SOURCE_DIR})
set_tests_properties(schemas PROPERTIES LABELS slow)

# update() of the controller allocates nothing: a binary of its own, since it replaces operator new.
add_executable(rcgain_controller_alloc test_controller_alloc.cpp)
target_compile_options(rcgain_controller_alloc PRIVATE ${RCGAIN_WARNINGS})
target_link_libraries(rcgain_controller_alloc PRIVATE rcgain GTest::gtest_main)
target_compile_definitions(rcgain_controller_alloc PRIVATE RCGAIN_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
gtest_discover_tests(rcgain_controller_alloc DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES PROPERTIES LABELS fast)

# The embedding example (examples/), run the way a user would.
# Six periods of the Puma560 case at its 1 kHz rate: the error falls (measured 3.1e-2 to 2.6e-3 rad).
add_test(NAME example_embed_controller COMMAND embed_controller ${PROJECT_SOURCE_DIR}/data/cases/puma560.json 63)
set_tests_properties(example_embed_controller PROPERTIES PASS_REGULAR_EXPRESSION "period 6: max \\|q - q_d\\| = [0-9.]+e-0[3-9]"
                     LABELS fast)

# The design page in a real browser: Debian's chromium driven by playwright-core from
# npm (tools/setup.sh installs both); exit 77 (skipped, with a message) where neither can be had.
# tools/make_design_screenshot.sh runs the same test to refresh reports/figures/design-page.png.
find_program(NODE_EXECUTABLE node)
if(NODE_EXECUTABLE)
  add_test(NAME browser_design_loop
           COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/design_loop.mjs $<TARGET_FILE:rcgain_cli>
                   ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/design-page.png)
  set_tests_properties(browser_design_loop PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 LABELS browser)
  # the page where nothing is certified at first: the map ranged, the diagnosis, a diverged run
  add_test(NAME browser_design_diagnosis
           COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/design_diagnosis.mjs $<TARGET_FILE:rcgain_cli>
                   ${PROJECT_SOURCE_DIR})
  set_tests_properties(browser_design_diagnosis PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 LABELS browser)
endif()
