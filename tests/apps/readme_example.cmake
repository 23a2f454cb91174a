# The README's constraint example is the compiled one: the lines between the
# [example] markers of tests/ipopt/constraint_example_test.cc, without their
# two-space indentation, appear in README.md word for word. (Read whole:
# file(STRINGS) would split the lines at their semicolons.)
file(READ ${SOURCE} source)
string(FIND "${source}" "// [example]\n" begin)
string(FIND "${source}" "  // [example end]" end)
if(begin EQUAL -1 OR end EQUAL -1 OR end LESS begin)
  message(FATAL_ERROR "no [example] block in ${SOURCE}")
endif()
math(EXPR begin "${begin} + 15")  # the marker line and the first line's indentation
math(EXPR length "${end} - ${begin}")
string(SUBSTRING "${source}" ${begin} ${length} block)
string(REPLACE "\n  " "\n" block "${block}")
file(READ ${README} readme)
string(FIND "${readme}" "${block}" at)
if(at EQUAL -1)
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/readme_example_expected.txt "${block}")
  message(FATAL_ERROR "README.md does not contain the example of ${SOURCE} (expected text: "
                      "${CMAKE_CURRENT_BINARY_DIR}/readme_example_expected.txt)")
endif()
message(STATUS "README.md shows the compiled example")
