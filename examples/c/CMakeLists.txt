# A symosc-generated controller in a MuJoCo closed loop, in C without Python.
#
#   cmake -S examples/c -B build -DMUJOCO_DIR=$(python -c "import mujoco, os; print(os.path.dirname(mujoco.__file__))")
#   cmake --build build
#
# MUJOCO_DIR: a folder with include/mujoco/mujoco.h and libmujoco.so[.X.Y.Z] (the mujoco
# wheel's package folder, or a MuJoCo release). SYMOSC_CONTROLLER_DIR: a generated folder
# (<prefix>.c, <prefix>.h, meta.json); default the committed Panda OSC.
cmake_minimum_required(VERSION 3.19)  # string(JSON)
project(symosc_closed_loop LANGUAGES C)

set(MUJOCO_DIR "" CACHE PATH "Folder with include/mujoco/mujoco.h and libmujoco.so*")
set(SYMOSC_CONTROLLER_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../../generated/panda/osc"
    CACHE PATH "symosc-generated controller folder (<prefix>.c, <prefix>.h, meta.json)")

# --- MuJoCo: headers and the shared library (the wheel ships libmujoco.so.X.Y.Z, possibly
# without an unversioned symlink: link the file itself; its SONAME is what the program needs).
if(NOT MUJOCO_DIR)
  message(FATAL_ERROR "MUJOCO_DIR is not set: pass -DMUJOCO_DIR=<folder of the mujoco Python package>")
endif()
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h PATHS "${MUJOCO_DIR}/include" NO_DEFAULT_PATH NO_CACHE)
file(GLOB MUJOCO_LIBRARIES "${MUJOCO_DIR}/libmujoco.so" "${MUJOCO_DIR}/libmujoco.so.*"
     "${MUJOCO_DIR}/lib/libmujoco.so" "${MUJOCO_DIR}/lib/libmujoco.so.*"
     "${MUJOCO_DIR}/libmujoco*.dylib" "${MUJOCO_DIR}/lib/libmujoco*.dylib")
list(LENGTH MUJOCO_LIBRARIES found)
if(NOT MUJOCO_INCLUDE_DIR OR found EQUAL 0)
  message(FATAL_ERROR "MUJOCO_DIR ${MUJOCO_DIR}: no include/mujoco/mujoco.h or libmujoco.so*")
endif()
list(SORT MUJOCO_LIBRARIES)
list(GET MUJOCO_LIBRARIES 0 MUJOCO_LIBRARY)  # the unversioned name sorts first when present
get_filename_component(MUJOCO_LIBRARY_DIR "${MUJOCO_LIBRARY}" DIRECTORY)
add_library(mujoco SHARED IMPORTED)
set_target_properties(mujoco PROPERTIES IMPORTED_LOCATION "${MUJOCO_LIBRARY}"
                      INTERFACE_INCLUDE_DIRECTORIES "${MUJOCO_INCLUDE_DIR}")
message(STATUS "MuJoCo: ${MUJOCO_LIBRARY}")

# --- The controller: <prefix> from meta.json's "library" (lib<prefix>.so), compiled with the
# flags symosc built its library with (meta.json "build"), so the torques are bit-identical.
set(meta_path "${SYMOSC_CONTROLLER_DIR}/meta.json")
if(NOT EXISTS "${meta_path}")
  message(FATAL_ERROR "SYMOSC_CONTROLLER_DIR ${SYMOSC_CONTROLLER_DIR}: no meta.json (not a generated folder)")
endif()
file(READ "${meta_path}" meta)
string(JSON library GET "${meta}" library)
string(REGEX REPLACE "^lib(.*)\\.[a-z]+$" "\\1" SYMOSC_PREFIX "${library}")
if(NOT EXISTS "${SYMOSC_CONTROLLER_DIR}/${SYMOSC_PREFIX}.c")
  message(FATAL_ERROR "${meta_path}: no ${SYMOSC_PREFIX}.c next to it")
endif()
string(JSON nflags LENGTH "${meta}" build flags)
set(controller_flags "")
math(EXPR last "${nflags} - 1")
foreach(i RANGE ${last})
  string(JSON flag GET "${meta}" build flags ${i})
  if(NOT flag MATCHES "^-(shared|fPIC|std=.*)$")  # a static library; the standard is C_STANDARD
    list(APPEND controller_flags "${flag}")
  endif()
endforeach()
message(STATUS "Controller: ${SYMOSC_CONTROLLER_DIR}/${SYMOSC_PREFIX}.c (${controller_flags} -std=c99)")

add_library(symosc_controller STATIC "${SYMOSC_CONTROLLER_DIR}/${SYMOSC_PREFIX}.c")
target_compile_options(symosc_controller PRIVATE ${controller_flags})
target_include_directories(symosc_controller PUBLIC "${SYMOSC_CONTROLLER_DIR}")
set_target_properties(symosc_controller PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)

# --- The loop.
add_executable(symosc_closed_loop closed_loop.c params.c so3.c)
target_compile_definitions(symosc_closed_loop PRIVATE SYMOSC_PREFIX=${SYMOSC_PREFIX}
                           "SYMOSC_CONTROLLER_HEADER=\"${SYMOSC_PREFIX}.h\"")
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  # No contraction into FMAs: the errors are rounded as in numpy/Pinocchio (so3.c says where
  # a fused multiply-add is meant).
  target_compile_options(symosc_closed_loop PRIVATE -O2 -ffp-contract=off -Wall -Wextra)
endif()
target_link_libraries(symosc_closed_loop PRIVATE symosc_controller mujoco m)
set_target_properties(symosc_closed_loop PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
                      BUILD_RPATH "${MUJOCO_LIBRARY_DIR}" INSTALL_RPATH "${MUJOCO_LIBRARY_DIR}")
