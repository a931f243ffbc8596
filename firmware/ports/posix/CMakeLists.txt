# posix port: the real firmware core as a host process, UART on a pseudo-terminal, flash in a
# file, PWM as an edge trace; real or virtual time.
add_executable(sma_posix ${SMA_CORE_SOURCES} main.c hal_posix.c)
target_include_directories(sma_posix PRIVATE ${SMA_CORE_INCLUDE} ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(sma_posix PRIVATE ${SMA_WARNINGS})
target_compile_definitions(sma_posix PRIVATE _GNU_SOURCE)

find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND)
  # Tick-exact edges in virtual time: the trace must equal the table's schedule exactly.
  add_test(NAME posix_trace_exact
           COMMAND ${Python3_EXECUTABLE} ${SMA_ROOT}/hil/check_trace.py $<TARGET_FILE:sma_posix>
                   ${CMAKE_CURRENT_BINARY_DIR}/trace-test)
endif()
