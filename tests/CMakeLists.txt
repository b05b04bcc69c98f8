find_package(GTest REQUIRED)
include(GoogleTest)

# ccge_add_test(<name> <sources...>): a GoogleTest binary registered with ctest.
function(ccge_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE ccge::core GTest::gtest GTest::gtest_main)
  ccge_target_warnings(${name})
  # Tests compute references in double on purpose; the core is held to float by the firmware
  # build, which keeps -Wdouble-promotion.
  target_compile_options(${name} PRIVATE -Wno-double-promotion)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST)
endfunction()

ccge_add_test(test_core
  test_rng.cpp
  test_activation_gradients.cpp
  test_mlp.cpp
  test_optim.cpp
  test_serialize.cpp
  test_eigen_guard.cpp)

# Separate binary: it replaces the global allocator to count allocations.
ccge_add_test(test_no_alloc test_no_alloc.cpp)
