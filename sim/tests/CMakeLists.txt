# Twin tests: one plain-assert executable per test_*.cpp, run by ctest, on synthetic tables.
add_library(smatwin_test_support STATIC support/table_writer.cpp)
target_include_directories(smatwin_test_support PUBLIC support)
target_link_libraries(smatwin_test_support PUBLIC sma_core)

add_executable(smatwin_mktable support/mktable.cpp)
target_link_libraries(smatwin_mktable PRIVATE smatwin_test_support)
set(SMATWIN_TEST_TABLES ${CMAKE_CURRENT_BINARY_DIR}/tables)
file(MAKE_DIRECTORY ${SMATWIN_TEST_TABLES})
add_custom_command(OUTPUT ${SMATWIN_TEST_TABLES}/test-misc.bin
  COMMAND smatwin_mktable ${SMATWIN_TEST_TABLES} DEPENDS smatwin_mktable
  COMMENT "synthetic tables for the twin's tests" VERBATIM)
add_custom_target(smatwin_test_tables ALL DEPENDS ${SMATWIN_TEST_TABLES}/test-misc.bin)

file(GLOB SMATWIN_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${SMATWIN_TESTS})
  get_filename_component(name ${src} NAME_WE)
  set(target sim_${name})
  add_executable(${target} ${src})
  target_link_libraries(${target} PRIVATE smatwin_core smatwin_test_support)
  if(name MATCHES "^test_sphere")
    target_link_libraries(${target} PRIVATE smatwin_sphere)
  endif()
  target_compile_options(${target} PRIVATE -O2 -UNDEBUG)
  target_compile_definitions(${target} PRIVATE SMATWIN_TEST_TABLES="${SMATWIN_TEST_TABLES}"
    SMATWIN_SCENES="${CMAKE_CURRENT_SOURCE_DIR}/../scenes")
  add_dependencies(${target} smatwin_test_tables)
  add_test(NAME ${target} COMMAND ${target})
endforeach()

# The CLI contract through the Python subprocess API (needs the venv from scripts/setup).
if(EXISTS ${SMA_ROOT}/.venv/bin/python)
  add_test(NAME sim_python_cli
    COMMAND ${SMA_ROOT}/.venv/bin/python -m pytest -q -p no:cacheprovider
            ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(sim_python_cli PROPERTIES ENVIRONMENT
    "SMATWIN=$<TARGET_FILE:smatwin>;SMATWIN_TEST_TABLES=${SMATWIN_TEST_TABLES}")
endif()
