# ctest check: every Catch2 test name must reach Catch intact. ctest keeps test commands as CMake
# lists, so a ';' in a TEST_CASE name splits it into fragments that match nothing (and Catch,
# without --warn NoTests, passes a run that matched nothing). Lists the names of every test
# executable given in EXES and fails on any name holding a ';'.
#   cmake -DEXES="a|b|c" -P check_test_names.cmake
string(REPLACE "|" ";" exes "${EXES}")
set(bad "")
set(total 0)
foreach(exe IN LISTS exes)
  if(exe STREQUAL "")
    continue()
  endif()
  execute_process(COMMAND "${exe}" --list-test-names-only OUTPUT_VARIABLE out RESULT_VARIABLE rc)
  if(rc LESS 0 OR out STREQUAL "")
    message(FATAL_ERROR "${exe}: cannot list its tests (result ${rc})")
  endif()
  # Count names and find ';' without letting CMake split on it: work on the text line by line.
  string(REGEX MATCHALL "[^\n]+" lines "${out}")
  foreach(line IN LISTS lines)
    math(EXPR total "${total} + 1")
  endforeach()
  string(REGEX MATCHALL "[^\n]*;[^\n]*" hits "${out}")
  if(hits)
    get_filename_component(n "${exe}" NAME)
    string(REPLACE ";" "<;>" shown "${hits}")
    set(bad "${bad}\n  ${n}: ${shown}")
  endif()
endforeach()
if(bad)
  message(FATAL_ERROR "test names with ';' (ctest would split them and run nothing):${bad}")
endif()
message(STATUS "${total} test names, none with ';'")
