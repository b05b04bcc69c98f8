# core: header-only, freestanding (no heap after construction, no exceptions, no RTTI,
# no iostream). Include <ccge/...> headers; never include Eigen before them.
add_library(ccge_core INTERFACE)
add_library(ccge::core ALIAS ccge_core)
target_include_directories(ccge_core INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ccge_core INTERFACE Eigen3::Eigen)
target_compile_features(ccge_core INTERFACE cxx_std_20)
