# Compiles bad_problems.cc with -DCASE=${CASE} (syntax and templates only)
# and expects: with MESSAGE "compiles", no error; otherwise a failure whose
# first error is the static_assert holding MESSAGE (ocp/problem.h); g++'s
# and clang's wordings.
#   cmake -DCXX=... -DINCLUDES="a;b" -DSOURCE=... -DCASE=N "-DMESSAGE=..." -P expect_compile_error.cmake
set(args -std=gnu++17 -fsyntax-only -DCASE=${CASE})
foreach(dir IN LISTS INCLUDES)
  # (-isystem /usr/include would hide libstdc++'s #include_next targets)
  if(NOT dir STREQUAL "/usr/include")
    list(APPEND args -isystem ${dir})
  endif()
endforeach()
execute_process(COMMAND ${CXX} ${args} ${SOURCE}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(MESSAGE STREQUAL "compiles")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "the well-formed problem does not compile:\n${err}")
  endif()
  return()
endif()
if(rc EQUAL 0)
  message(FATAL_ERROR "case ${CASE} compiled; expected the error \"${MESSAGE}\"")
endif()
# Readable: the first error is the static_assert, and it holds MESSAGE
# (not pages of template errors before it).
string(FIND "${err}" "error:" first)
if(first EQUAL -1)
  message(FATAL_ERROR "case ${CASE} failed without an error line:\n${err}")
endif()
string(SUBSTRING "${err}" ${first} -1 rest)
string(FIND "${rest}" "\n" eol)
string(SUBSTRING "${rest}" 0 ${eol} line)
if(NOT line MATCHES "^error: (static assertion failed|static_assert failed)")
  message(FATAL_ERROR "case ${CASE}: the first error is not the static_assert:\n${err}")
endif()
string(FIND "${line}" "${MESSAGE}" at)
if(at EQUAL -1)
  message(FATAL_ERROR "case ${CASE}: the first error does not say \"${MESSAGE}\":\n${line}\n${err}")
endif()
