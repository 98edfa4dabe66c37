# Checks that each int8 body compiled with its own ISA flags (kernels/int8/x86/int8_body_*.cpp)
# exports nothing but its Int8GemmBody: a weak (inline / template) symbol defined there could
# be the copy the linker keeps for generic code, which would then run AVX-512 or VNNI
# instructions on a CPU without them. Run by ctest: cmake -DNM=... -DOBJECTS=a.o;b.o;... -P this file.
set(checked 0)
foreach(object ${OBJECTS})
  if(NOT object MATCHES "int8_body_(avx2|avxvnni|avx512bw|avx512vnni)\\.cpp\\.o$")
    continue()
  endif()
  execute_process(COMMAND ${NM} --defined-only --extern-only ${object}
                  OUTPUT_VARIABLE symbols RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${NM} failed on ${object}")
  endif()
  string(REGEX REPLACE "\n$" "" symbols "${symbols}")
  string(REPLACE "\n" ";" symbols "${symbols}")
  foreach(line ${symbols})
    # AddressSanitizer adds an ODR indicator (data) per global: allowed.
    if(NOT line MATCHES " [DB] (__odr_asan\\.)?_ZN4lwit11int8_detail[0-9]+kInt8Body[A-Za-z0-9]+E$")
      message(FATAL_ERROR "${object} exports more than its Int8GemmBody: ${line}")
    endif()
  endforeach()
  message(STATUS "${object}: exports only its Int8GemmBody")
  math(EXPR checked "${checked} + 1")
endforeach()
if(NOT checked EQUAL 4)
  message(FATAL_ERROR "expected the 4 x86 int8 body objects among the library's objects, found ${checked}")
endif()
