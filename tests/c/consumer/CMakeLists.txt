# A user's project, as the README describes it: pmleg::pmleg from a generated c/
# folder (PMLEG_SOURCE_DIR: add_subdirectory) or from an install (find_package,
# with the install prefix in CMAKE_PREFIX_PATH). Built by tests/test_c_package.py.
cmake_minimum_required(VERSION 3.13...3.25)
project(pmleg_consumer LANGUAGES C)

set(PMLEG_SOURCE_DIR "" CACHE PATH "a generated c/ folder for add_subdirectory; empty: find_package(pmleg)")
set(PMLEG_VERSION "" CACHE STRING "the version find_package asks for; empty: any")

if(PMLEG_SOURCE_DIR)
  add_subdirectory(${PMLEG_SOURCE_DIR} pmleg)
else()
  find_package(pmleg ${PMLEG_VERSION} CONFIG REQUIRED)
endif()

add_executable(consumer main.c)
set_target_properties(consumer PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(consumer PRIVATE -Wall -Wextra -Wpedantic -Wconversion -Werror)
endif()
target_link_libraries(consumer PRIVATE pmleg::pmleg)
