# Tests of the virtual board and replay: plain-assert executables, one per unit, run by ctest.
file(GLOB SMATWIN_SERVE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${SMATWIN_SERVE_TESTS})
  get_filename_component(name ${src} NAME_WE)
  set(target serve_${name})
  add_executable(${target} ${src})
  target_link_libraries(${target} PRIVATE smatwin_serve smatwin_test_support)
  target_compile_options(${target} PRIVATE -O2 -UNDEBUG)
  target_compile_definitions(${target} PRIVATE
    SMATWIN_TABLES_DIR="${CMAKE_BINARY_DIR}/sim/tables"
    SMATWIN_SCENES="${SMA_ROOT}/sim/scenes")
  add_dependencies(${target} sim_tables)
  add_test(NAME ${target} COMMAND ${target})
endforeach()
