# Host platform: file I/O helpers and the `ccge` command-line tool.
find_package(CLI11 CONFIG REQUIRED)

add_library(ccge_host STATIC src/file_io.cpp)
add_library(ccge::host ALIAS ccge_host)
target_include_directories(ccge_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ccge_host PUBLIC ccge::core)
ccge_target_warnings(ccge_host)

add_executable(ccge src/main.cpp src/demo.cpp)
target_link_libraries(ccge PRIVATE ccge::host CLI11::CLI11)
ccge_target_warnings(ccge)
