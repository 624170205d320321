# CMake toolchain file for the ATmega2560 (Arduino Mega 2560) with avr-gcc and bare avr-libc.
# Used by firmware/CMakeLists.txt (cmake -S firmware -B build/fw
#   -DCMAKE_TOOLCHAIN_FILE=cmake/avr-toolchain.cmake), and by cmake/firmware.cmake, which
# cross-builds firmware/ from the host build.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR avr)

set(HC_AVR_MCU atmega2560 CACHE STRING "avr-gcc -mmcu")
set(HC_AVR_F_CPU 16000000 CACHE STRING "CPU clock, Hz (the Mega's crystal)")

find_program(CMAKE_C_COMPILER avr-gcc REQUIRED)
find_program(CMAKE_CXX_COMPILER avr-g++ REQUIRED)
find_program(HC_AVR_OBJCOPY avr-objcopy REQUIRED)
find_program(HC_AVR_SIZE avr-size REQUIRED)
find_program(HC_AVRDUDE avrdude)

# No host libraries or programs leak into the cross build; avr-libc comes with the compiler.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
# The compiler checks link a full program; avr-gcc can, but without -mmcu it would pick avr2.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(CMAKE_C_FLAGS_INIT "-mmcu=${HC_AVR_MCU} -DF_CPU=${HC_AVR_F_CPU}UL")
set(CMAKE_CXX_FLAGS_INIT "-mmcu=${HC_AVR_MCU} -DF_CPU=${HC_AVR_F_CPU}UL")
set(CMAKE_EXE_LINKER_FLAGS_INIT "-mmcu=${HC_AVR_MCU}")
