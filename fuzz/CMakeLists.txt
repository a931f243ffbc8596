# libFuzzer targets (clang only): the firmware's link and commands, the table validator, the
# store's boot-time slot choice and the twin's scene parser; ctest replays corpus + regressions.
if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang" OR NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "SMA_FUZZ needs clang (libFuzzer): use `cmake --preset fuzz`")
endif()

# The code under test gets the fuzzer's coverage instrumentation (fuzzer-no-link) as well as
# the sanitizers, so libFuzzer sees every branch of the core, not only of the harness.
set(SMA_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
    -fno-omit-frame-pointer -g -O2)
set(SMA_FUZZ_LINK -fsanitize=fuzzer,address,undefined)

add_library(sma_core_fuzz STATIC ${SMA_CORE_SOURCES})
target_include_directories(sma_core_fuzz PUBLIC ${SMA_CORE_INCLUDE})
target_compile_options(sma_core_fuzz PRIVATE ${SMA_FUZZ_FLAGS} -Wall -Wextra -Werror)
# The run check replays up to millions of periods of the limit state machine per table: with
# comparison tracing there, 80 % of the time went to __sanitizer_cov_trace_cmp*. Its compares
# are on the evolving guard state, not on input bytes, so edge coverage is kept and only the
# compare hints are dropped (this scope only; the firmware's own build is unaffected).
set_source_files_properties(${SMA_ROOT}/firmware/core/limits.c ${SMA_ROOT}/firmware/core/player.c
                            PROPERTIES COMPILE_OPTIONS "-fno-sanitize-coverage=trace-cmp")

# The firmware target validates its (few, fixed) tables at every upload and reboot and runs
# thousands of ticks per input: there the compare hints of the table code and of the per-tick
# state machines (firmware.c's tick, guard, fault, telemetry) are pure cost (they compare the
# evolving state and the clock, not input bytes; 60 % of the time went to
# __sanitizer_cov_trace_*cmp*), so it links a copy of the core without them. The frame decoder
# (proto.c), the dispatcher (cmd.c) and the store keep theirs: there the input is compared.
add_library(sma_core_fuzz_fw STATIC ${SMA_CORE_SOURCES})
target_include_directories(sma_core_fuzz_fw PUBLIC ${SMA_CORE_INCLUDE})
target_compile_options(sma_core_fuzz_fw PRIVATE ${SMA_FUZZ_FLAGS} -Wall -Wextra -Werror)
foreach(f table firmware guard fault telemetry)
  set_source_files_properties(${SMA_ROOT}/firmware/core/${f}.c PROPERTIES COMPILE_OPTIONS
      "$<$<STREQUAL:$<TARGET_PROPERTY:NAME>,sma_core_fuzz_fw>:-fno-sanitize-coverage=trace-cmp>")
endforeach()
# A CRC's loop compares only its counter, in every target.
set_source_files_properties(${SMA_ROOT}/firmware/core/crc32.c PROPERTIES COMPILE_OPTIONS
                            "-fno-sanitize-coverage=trace-cmp")

add_library(smatwin_scene_fuzz STATIC ${SMA_ROOT}/sim/src/toml.cpp
            ${SMA_ROOT}/sim/src/scene_reader.cpp ${SMA_ROOT}/sim/src/scene_parse.cpp)
target_include_directories(smatwin_scene_fuzz PUBLIC ${SMA_ROOT}/sim/src)
target_compile_options(smatwin_scene_fuzz PRIVATE ${SMA_FUZZ_FLAGS})

set(SMA_FUZZ_TARGETS firmware table store scene)
add_custom_target(fuzzers)
foreach(t ${SMA_FUZZ_TARGETS})
  if(t STREQUAL "scene")
    add_executable(fuzz_${t} src/fuzz_${t}.cpp)
    target_link_libraries(fuzz_${t} PRIVATE smatwin_scene_fuzz)
  else()
    add_executable(fuzz_${t} src/fuzz_${t}.c ${SMA_ROOT}/firmware/tests/support/test_support.c)
    target_include_directories(fuzz_${t} PRIVATE ${SMA_ROOT}/firmware/tests/support
                               ${SMA_ROOT}/firmware/tests)
    # The store's slot choice validates whole tables at every boot: the table code's compare
    # hints are cost there too (its input compares are in store.c, which keeps them).
    if(t STREQUAL "firmware" OR t STREQUAL "store")
      target_link_libraries(fuzz_${t} PRIVATE sma_core_fuzz_fw)
    else()
      target_link_libraries(fuzz_${t} PRIVATE sma_core_fuzz)
    endif()
  endif()
  # -Wno-unused-function: the in-memory hal and host are headers of static helpers.
  target_compile_options(fuzz_${t} PRIVATE ${SMA_FUZZ_FLAGS} -Wall -Wextra -Werror -Wno-unused-function)
  # The firmware harness's own compares are on its model of the limits, not on the input.
  if(t STREQUAL "firmware")
    target_compile_options(fuzz_${t} PRIVATE -fno-sanitize-coverage=trace-cmp)
  endif()
  target_link_options(fuzz_${t} PRIVATE ${SMA_FUZZ_LINK})
  target_compile_definitions(fuzz_${t} PRIVATE SMA_VECTORS_DIR="${SMA_VECTORS}")
  add_dependencies(fuzzers fuzz_${t})

  # Replays: every checked-in seed and every regression input, once each (a crash fails).
  foreach(kind corpus regressions)
    file(GLOB inputs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${kind}/${t}/*)
    list(FILTER inputs EXCLUDE REGEX "README")
    if(inputs)
      add_test(NAME fuzz_${t}_${kind} COMMAND fuzz_${t} ${inputs})
      set_tests_properties(fuzz_${t}_${kind} PROPERTIES LABELS fuzz)
    endif()
  endforeach()
endforeach()
