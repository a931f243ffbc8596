# stm32f4 port (STM32F405/407, the prototype driver board class): builds the image (.elf, .bin,
# .hex) in the arm preset. It cannot run in CI; docs/ports.md shows how to flash a board.
include(${CMAKE_CURRENT_LIST_DIR}/../common-cortexm/cortexm.cmake)

set(SMA_STM32_BOARD "smadrive-22" CACHE STRING "Built-in board of the stm32f4 image (smadrive-9 or smadrive-22)")

add_executable(smadrive-stm32f4 ${CMAKE_CURRENT_LIST_DIR}/stm32_port.c)
target_include_directories(smadrive-stm32f4 PRIVATE ${CMAKE_CURRENT_LIST_DIR} ${SMA_CORE_INCLUDE})
# 115200 is the hal contract; 22-channel edge telemetry at a 10 ms PWM period needs ~35 kB/s,
# more than 115200 baud carries (the core reports the loss): raise it with -DSMA_STM32_BAUD=921600.
set(SMA_STM32_BAUD 115200 CACHE STRING "USART1 baud rate of the stm32f4 image")
target_compile_definitions(smadrive-stm32f4 PRIVATE SMA_STM32_BOARD="${SMA_STM32_BOARD}"
                           SMA_STM32_BAUD=${SMA_STM32_BAUD}u)
# GNU C for the range designator of the vector table.
set_target_properties(smadrive-stm32f4 PROPERTIES C_EXTENSIONS ON)
target_compile_options(smadrive-stm32f4 PRIVATE ${SMA_WARNINGS})
sma_cortexm_image(smadrive-stm32f4 ${CMAKE_CURRENT_LIST_DIR}/stm32f4.ld)

# The whole .bin spans the table-slot sectors 1-2 (as 0xFF): flashing it erases the stored
# tables. These two pieces (sector 0; sectors 3+) can be written without touching the slots.
add_custom_command(TARGET smadrive-stm32f4 POST_BUILD
  COMMAND ${CMAKE_OBJCOPY} -O binary -j .boot $<TARGET_FILE:smadrive-stm32f4>
          $<TARGET_FILE_DIR:smadrive-stm32f4>/smadrive-stm32f4-boot.bin
  COMMAND ${CMAKE_OBJCOPY} -O binary -j .text -j .ARM.exidx -j .data $<TARGET_FILE:smadrive-stm32f4>
          $<TARGET_FILE_DIR:smadrive-stm32f4>/smadrive-stm32f4-app.bin
  VERBATIM)
