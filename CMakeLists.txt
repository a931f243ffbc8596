# Top-level build: the host build (firmware core, tests, posix port, twin) or, with the arm
# toolchain preset, the Cortex-M images. Use the presets: `cmake --preset host`, see README.
cmake_minimum_required(VERSION 3.20)

if(CMAKE_CROSSCOMPILING)
  project(smadrive LANGUAGES C ASM)
else()
  project(smadrive LANGUAGES C CXX)
endif()

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(SMA_SANITIZE "Build host code with AddressSanitizer and UBSan" OFF)
option(SMA_FUZZ "Build the libFuzzer targets in fuzz/ (clang; preset fuzz)" OFF)
if(SMA_SANITIZE AND NOT CMAKE_CROSSCOMPILING)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  # In C++ (the twin: Eigen code) UBSan's null and alignment checks guard every element access
  # and cost half the compile time and most of the run time of the sanitized build (measured:
  # sphere_forces.cpp 27.5 s to compile with them, 14.0 s without). There ASan itself reports a
  # null dereference (SEGV with its stack), and Eigen's own asserts (on: no NDEBUG here) check
  # its types' alignment. C (the firmware core, also inside the twin) keeps both checks: on a
  # Cortex-M4 an unaligned LDRD or LDM faults.
  add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-fno-sanitize=null,alignment>)
  # ASan's use-after-scope check poisons and unpoisons every local at each scope's entry and exit;
  # Eigen's small fixed-size temporaries are locals by the thousand per force evaluation, so in
  # the twin it cost more than all the other checks together (measured, one build per variant:
  # sim_test_sphere_stability 49.6-54.7 s with it whatever else was changed, -O1, no Eigen
  # asserts or no UBSan; 19.5 s without it; sim_test_coil 22.7-23.6 s and 7.7 s). What it alone
  # finds, a pointer to a local kept past the local's block, is left to the C code (firmware,
  # where a dangling stack pointer is likelier) which keeps the check; stack redzones stay.
  add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-fno-sanitize-address-use-after-scope>)
  add_link_options(-fsanitize=address,undefined)
endif()

set(SMA_ROOT ${CMAKE_CURRENT_SOURCE_DIR})
set(SMA_VECTORS ${CMAKE_CURRENT_SOURCE_DIR}/tests/vectors)

enable_testing()
add_subdirectory(firmware)
if(NOT CMAKE_CROSSCOMPILING AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/sim/CMakeLists.txt)
  add_subdirectory(sim)
endif()
if(SMA_FUZZ AND NOT CMAKE_CROSSCOMPILING)
  add_subdirectory(fuzz)
endif()
