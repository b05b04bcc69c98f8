# Warning flags shared by every ccge target (host and Cortex-M).
set(CCGE_WARNING_FLAGS
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align
  -Woverloaded-virtual -Wnull-dereference -Wdouble-promotion -Wformat=2
  -Wimplicit-fallthrough
  # GCC 12 false positive inside Eigen 3.4's row-major GEMV tail loop (tiny fixed sizes).
  $<$<CXX_COMPILER_ID:GNU>:-Wno-aggressive-loop-optimizations>)
if(CCGE_WERROR)
  list(APPEND CCGE_WARNING_FLAGS -Werror)
endif()

# ccge_target_warnings(<target>): apply the project warning set to a target.
function(ccge_target_warnings target)
  target_compile_options(${target} PRIVATE
    $<$<COMPILE_LANGUAGE:CXX>:${CCGE_WARNING_FLAGS}>
    $<$<COMPILE_LANGUAGE:C>:-Wall -Wextra -Wdouble-promotion $<$<BOOL:${CCGE_WERROR}>:-Werror>>)
endfunction()
