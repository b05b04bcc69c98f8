# core: header-only, freestanding (no heap after construction, no exceptions, no RTTI,
# no iostream). Include <ccge/...> headers; never include Eigen before them.
# Everything the core needs to compile travels with the target: C++20 and Eigen. Its Eigen
# configuration (EIGEN_NO_MALLOC, EIGEN_NO_IO, the eigen_assert trap) is set by
# ccge/eigen.hpp itself, so there are no compile definitions to carry.
add_library(ccge_core INTERFACE)
add_library(ccge::core ALIAS ccge_core)
target_include_directories(ccge_core INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(ccge_core INTERFACE Eigen3::Eigen)
target_compile_features(ccge_core INTERFACE cxx_std_20)
set_target_properties(ccge_core PROPERTIES EXPORT_NAME core)

if(CCGE_INSTALL)
  install(DIRECTORY include/ccge DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          FILES_MATCHING PATTERN "*.hpp")
  install(TARGETS ccge_core EXPORT ccgeTargets)
endif()
