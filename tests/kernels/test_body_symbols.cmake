# Checks that every kernel body unit compiled with its own ISA flags (kernels/simd/*_body.cpp,
# once per vector ISA) exports nothing but its body struct: a weak (inline / template) symbol
# defined there could be the copy the linker keeps for generic code, which would then run
# AVX-512 instructions on a CPU without them. Run by ctest:
#   cmake -DNM=... -DOBJECTS=a.o;b.o;... -P this file.
set(checked 0)
foreach(object ${OBJECTS})
  if(NOT object MATCHES "/kernels/simd/[a-z0-9_]+_body\\.cpp\\.o$")
    continue()
  endif()
  execute_process(COMMAND ${NM} --defined-only --extern-only ${object}
                  OUTPUT_VARIABLE symbols RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${NM} failed on ${object}")
  endif()
  string(REGEX REPLACE "\n$" "" symbols "${symbols}")
  string(REPLACE "\n" ";" symbols "${symbols}")
  set(bodies 0)
  foreach(line ${symbols})
    # lwit::kernels::<isa>::k<Op>Body; AddressSanitizer adds an ODR indicator per global.
    set(body "_ZN4lwit7kernels[0-9]+(avx2|avx512|neon)[0-9]+k[A-Za-z0-9]+BodyE")
    if(line MATCHES " [DR] ${body}$")
      math(EXPR bodies "${bodies} + 1")
    elseif(NOT line MATCHES " B __odr_asan\\.${body}$")
      message(FATAL_ERROR "${object} exports more than its body: ${line}")
    endif()
  endforeach()
  if(NOT bodies EQUAL 1)
    message(FATAL_ERROR "${object} exports ${bodies} bodies, not one")
  endif()
  message(STATUS "${object}: exports only its body")
  math(EXPR checked "${checked} + 1")
endforeach()
if(checked EQUAL 0)
  message(FATAL_ERROR "no kernel body object among the objects given")
endif()
