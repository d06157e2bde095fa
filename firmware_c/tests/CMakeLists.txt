# C unit tests, run by CTest.
foreach(name table smc gs fixed)
  add_executable(test_${name} test_${name}.c)
  target_link_libraries(test_${name} PRIVATE alvap m)
  # The strict set of the library, less -Wdouble-promotion (the checks
  # compare float results against double expectations on purpose).
  target_compile_options(test_${name} PRIVATE -Wall -Wextra -Wpedantic -Wconversion -Wshadow
                         -Wno-unused-function -Werror)
  add_test(NAME c_${name} COMMAND test_${name})
endforeach()
