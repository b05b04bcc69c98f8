# Test driver: the out-of-tree example firmware project (examples/firmware-project) built
# against ccge as a package and run under QEMU.
#   cmake -DMODE=install|subdirectory -DCCGE_SOURCE_DIR=<repo> -DCCGE_BUILD_DIR=<this build>
#         -DWORK_DIR=<scratch dir> -DTOOLCHAIN_NAME=toolchain-cortex-m7.cmake
#         -DGENERATOR=<generator> -DPOLICY_HEADER=<policy.hpp> -DGUARD_HEADER=<guard.hpp>
#         -P run_firmware_project.cmake
# install: `cmake --install` of this build tree to WORK_DIR/prefix, then the project finds it
# with find_package(ccge) and the installed toolchain file; subdirectory: the project adds the
# source tree with add_subdirectory. Any failing step fails the test.
foreach(v MODE CCGE_SOURCE_DIR CCGE_BUILD_DIR WORK_DIR TOOLCHAIN_NAME GENERATOR POLICY_HEADER
          GUARD_HEADER)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "run_firmware_project.cmake: -D${v}=... is required")
  endif()
endforeach()

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(last_output "${out}${err}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR}/exported)
file(COPY_FILE ${POLICY_HEADER} ${WORK_DIR}/exported/policy.hpp)
file(COPY_FILE ${GUARD_HEADER} ${WORK_DIR}/exported/guard.hpp)
set(project_dir ${CCGE_SOURCE_DIR}/examples/firmware-project)
set(args -S ${project_dir} -B ${WORK_DIR}/build -G ${GENERATOR} -DCMAKE_BUILD_TYPE=Release
         -DCCGE_EXPORTED_DIR=${WORK_DIR}/exported)

if(MODE STREQUAL "install")
  set(prefix ${WORK_DIR}/prefix)
  run(${CMAKE_COMMAND} --install ${CCGE_BUILD_DIR} --prefix ${prefix})
  foreach(f include/ccge/rl/guard.hpp share/cmake/ccge/ccgeConfig.cmake
            share/cmake/ccge/ccgeConfigVersion.cmake share/ccge/mps2/mps2.ld
            share/ccge/cmake/${TOOLCHAIN_NAME})
    if(NOT EXISTS ${prefix}/${f})
      message(FATAL_ERROR "the install did not write ${f}")
    endif()
  endforeach()
  list(APPEND args -DCMAKE_TOOLCHAIN_FILE=${prefix}/share/ccge/cmake/${TOOLCHAIN_NAME}
       -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
elseif(MODE STREQUAL "subdirectory")
  list(APPEND args -DCMAKE_TOOLCHAIN_FILE=${CCGE_SOURCE_DIR}/cmake/${TOOLCHAIN_NAME}
       -DCCGE_SOURCE_DIR=${CCGE_SOURCE_DIR})
else()
  message(FATAL_ERROR "MODE must be install or subdirectory")
endif()

run(${CMAKE_COMMAND} ${args})
if(MODE STREQUAL "install")
  # The package must be the installed one, not the source tree.
  file(STRINGS ${WORK_DIR}/build/CMakeCache.txt ccge_dir REGEX "^ccge_DIR:")
  if(NOT ccge_dir MATCHES "${WORK_DIR}/prefix/")
    message(FATAL_ERROR "find_package(ccge) did not find the installed package: ${ccge_dir}")
  endif()
endif()
run(${CMAKE_COMMAND} --build ${WORK_DIR}/build)
run(${CMAKE_CTEST_COMMAND} --test-dir ${WORK_DIR}/build --output-on-failure)
execute_process(COMMAND ${CMAKE_CTEST_COMMAND} --test-dir ${WORK_DIR}/build -V
                OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(REGEX MATCH "flight: policy probes[^\n]*" summary "${out}${err}")
message(STATUS "${MODE}: ${summary}")
