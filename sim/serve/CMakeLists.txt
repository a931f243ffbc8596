# The twin as a virtual board (smatwin serve) and edge replay (smatwin replay): a library the
# smatwin CLI links, with its own tests. The firmware runtime is sma_core, unchanged; this
# directory provides its hal.
add_library(smatwin_serve STATIC twin_board.cpp twin_hal.cpp link.cpp edges.cpp serve.cpp
                                 replay.cpp)
target_include_directories(smatwin_serve PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(smatwin_serve PUBLIC smatwin_core smatwin_sphere sma_core)
target_compile_options(smatwin_serve PRIVATE -Wall -Wextra -Werror -Wshadow -O2)
target_compile_definitions(smatwin_serve PRIVATE
  SMATWIN_DEFAULT_SCENE="${SMA_ROOT}/sim/scenes/bf-crawl.toml")

add_subdirectory(tests)
