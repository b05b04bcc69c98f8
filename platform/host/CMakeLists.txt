# Host platform: file I/O helpers and the `ccge` command-line tool.
find_package(CLI11 CONFIG REQUIRED)

add_library(ccge_host STATIC src/file_io.cpp)
add_library(ccge::host ALIAS ccge_host)
target_include_directories(ccge_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ccge_host PUBLIC ccge::core)
ccge_target_warnings(ccge_host)

add_executable(ccge src/main.cpp src/demo.cpp src/fly.cpp)
target_link_libraries(ccge PRIVATE ccge::host ccge::sim CLI11::CLI11)
ccge_target_warnings(ccge)

# The command-line tool, end to end: flying the oracle writes a trajectory; bad input is refused.
add_test(NAME ccge_fly_waypoints COMMAND ccge fly --task waypoints --episodes 2 --out ${CMAKE_CURRENT_BINARY_DIR}/fly-test)
set_tests_properties(ccge_fly_waypoints PROPERTIES PASS_REGULAR_EXPRESSION "mean targets reached")
add_test(NAME ccge_fly_rejects_bad_task COMMAND ccge fly --task nope)
set_tests_properties(ccge_fly_rejects_bad_task PROPERTIES WILL_FAIL TRUE)
add_test(NAME ccge_demo_short COMMAND ccge demo --steps 200 --out ${CMAKE_CURRENT_BINARY_DIR}/demo-test)
set_tests_properties(ccge_demo_short PROPERTIES PASS_REGULAR_EXPRESSION "reloaded: grid MSE")
