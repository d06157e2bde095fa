# C unit tests, run by CTest.
foreach(name table smc gs fixed)
  add_executable(test_${name} test_${name}.c)
  target_link_libraries(test_${name} PRIVATE alvap m)
  target_compile_options(test_${name} PRIVATE -Wall -Wextra -Werror -Wno-unused-function)
  add_test(NAME c_${name} COMMAND test_${name})
endforeach()
