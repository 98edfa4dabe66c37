# Checks that each kernel body unit compiled with its own ISA flags exports nothing but its
# body: a weak (inline / template) symbol defined there could be the copy the linker keeps for
# generic code, which would then run AVX-512 or VNNI instructions on a CPU without them.
# Run by ctest:
#   cmake -DNM=... -DOBJECTS=a.o;b.o;... -DOBJECT_REGEX=... -DBODY_REGEX=... [-DEXPECT=n] -P this file
# OBJECT_REGEX picks the body objects among OBJECTS; BODY_REGEX is the body's mangled name;
# EXPECT, if given, is how many body objects there must be (else at least one).
set(checked 0)
foreach(object ${OBJECTS})
  if(NOT object MATCHES "${OBJECT_REGEX}")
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
    # AddressSanitizer adds an ODR indicator (data) per global: allowed.
    if(line MATCHES " [BDR] ${BODY_REGEX}$")
      math(EXPR bodies "${bodies} + 1")
    elseif(NOT line MATCHES " B __odr_asan\\.${BODY_REGEX}$")
      message(FATAL_ERROR "${object} exports more than its body: ${line}")
    endif()
  endforeach()
  if(NOT bodies EQUAL 1)
    message(FATAL_ERROR "${object} exports ${bodies} bodies, not one")
  endif()
  message(STATUS "${object}: exports only its body")
  math(EXPR checked "${checked} + 1")
endforeach()
if(DEFINED EXPECT AND NOT checked EQUAL EXPECT)
  message(FATAL_ERROR "expected ${EXPECT} body objects among the objects given, found ${checked}")
elseif(checked EQUAL 0)
  message(FATAL_ERROR "no kernel body object among the objects given")
endif()
