# C++ headers (and, where javac exists, a jar for lcm-spy) generated from the .lcm definitions
# into the build tree at build time. Generated code is never committed or edited.
file(GLOB CHER_LCM_TYPES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
set(cpp_out ${CMAKE_BINARY_DIR}/include)
set(cpp_headers "")
foreach(type_file ${CHER_LCM_TYPES})
  get_filename_component(type_name ${type_file} NAME_WE)
  list(APPEND cpp_headers ${cpp_out}/cher/${type_name}.hpp)
endforeach()
add_custom_command(
  OUTPUT ${cpp_headers}
  COMMAND ${CHER_LCM_GEN} --cpp --cpp-hpath ${cpp_out} ${CHER_LCM_TYPES}
  DEPENDS ${CHER_LCM_TYPES}
  COMMENT "lcm-gen: C++ message headers"
  VERBATIM)
add_custom_target(cher_lcmtypes_cpp ALL DEPENDS ${cpp_headers})
add_library(cher_lcmtypes INTERFACE)
add_library(cher::lcmtypes ALIAS cher_lcmtypes)
add_dependencies(cher_lcmtypes cher_lcmtypes_cpp)
# SYSTEM: lcm-gen's code for nested types trips -Wpedantic, and generated code is not ours to fix
target_include_directories(cher_lcmtypes SYSTEM INTERFACE ${cpp_out})
target_link_libraries(cher_lcmtypes INTERFACE cher::lcm)

# The Java jar lets lcm-spy decode every CHER channel.
find_file(CHER_LCM_JAR lcm.jar PATHS /usr/share/java NO_DEFAULT_PATH)
if(Java_JAVAC_EXECUTABLE AND Java_JAR_EXECUTABLE AND CHER_LCM_JAR)
  set(java_src ${CMAKE_BINARY_DIR}/lcmtypes/java)
  set(java_jar ${CMAKE_BINARY_DIR}/lcmtypes/cher_lcmtypes.jar)
  add_custom_command(
    OUTPUT ${java_jar}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${java_src}
    COMMAND ${CHER_LCM_GEN} --java --jpath ${java_src}/src ${CHER_LCM_TYPES}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${java_src}/classes
    COMMAND sh -c "${Java_JAVAC_EXECUTABLE} -nowarn -cp ${CHER_LCM_JAR} -d ${java_src}/classes ${java_src}/src/cher/*.java"
    COMMAND ${Java_JAR_EXECUTABLE} cf ${java_jar} -C ${java_src}/classes .
    DEPENDS ${CHER_LCM_TYPES}
    COMMENT "lcm-gen: Java message classes for lcm-spy"
    VERBATIM)
  add_custom_target(cher_lcmtypes_java ALL DEPENDS ${java_jar})
else()
  message(STATUS "cher: javac or lcm.jar not found; the lcm-spy types jar is not built")
endif()
