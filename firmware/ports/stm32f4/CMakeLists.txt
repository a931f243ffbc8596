# stm32f4 port (STM32F405/407, the prototype driver board class): builds the image (.elf, .bin,
# .hex) in the arm preset. It cannot run in CI; docs/ports.md shows how to flash a board.
include(${CMAKE_CURRENT_LIST_DIR}/../common-cortexm/cortexm.cmake)

set(SMA_STM32_BOARD "smadrive-22" CACHE STRING "Built-in board of the stm32f4 image (smadrive-9 or smadrive-22)")

add_executable(smadrive-stm32f4 ${CMAKE_CURRENT_LIST_DIR}/stm32_port.c)
target_include_directories(smadrive-stm32f4 PRIVATE ${CMAKE_CURRENT_LIST_DIR} ${SMA_CORE_INCLUDE})
target_compile_definitions(smadrive-stm32f4 PRIVATE SMA_STM32_BOARD="${SMA_STM32_BOARD}")
# GNU C for the range designator of the vector table.
set_target_properties(smadrive-stm32f4 PROPERTIES C_EXTENSIONS ON)
target_compile_options(smadrive-stm32f4 PRIVATE ${SMA_WARNINGS})
sma_cortexm_image(smadrive-stm32f4 ${CMAKE_CURRENT_LIST_DIR}/stm32f4.ld)
