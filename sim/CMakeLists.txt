# sim: multirotor dynamics on ODE (libode from Debian), the QuadX tasks and Pendulum.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)

add_library(ccge_sim STATIC
  src/quadx.cpp
  src/quadx_tasks.cpp)
add_library(ccge::sim ALIAS ccge_sim)
target_include_directories(ccge_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# ODE's headers stay private to the .cpp files (quadx.hpp forward-declares its handle types).
target_link_libraries(ccge_sim PUBLIC ccge::core PRIVATE PkgConfig::ODE)
ccge_target_warnings(ccge_sim)
