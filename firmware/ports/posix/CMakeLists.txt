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

# valgrind-clean: the posix port installs a table, plays it for 5 s of virtual time and exits,
# with no invalid access and no leak (issue 7: the host port under valgrind in CI).
find_program(VALGRIND valgrind)
if(VALGRIND AND NOT SMA_SANITIZE)
  foreach(case circular:9 sphere:22)
    string(REPLACE ":" ";" parts ${case})
    list(GET parts 0 vec)
    list(GET parts 1 ch)
    add_test(NAME posix_valgrind_${vec}
             COMMAND sh -c "rm -f \"$1\" && exec \"$0\" -q --error-exitcode=3 --leak-check=full --errors-for-leak-kinds=definite,indirect \"$2\" --flash \"$1\" --channels ${ch} --virtual-time --install \"$3\" --run 0 --trace \"$1.trace\" --exit-after-ticks 50000"
                     ${VALGRIND} ${CMAKE_CURRENT_BINARY_DIR}/valgrind-${vec}.flash
                     $<TARGET_FILE:sma_posix> ${SMA_VECTORS}/valid/${vec}/table.bin)
  endforeach()
endif()
