# Run by cpack after it has written the packages (CPACK_POST_BUILD_SCRIPTS, cmake/Package.cmake):
# mends the -dbgsym .ddeb (packaging/deb/dbgsym-fixup.sh says what and why).
foreach(file IN LISTS CPACK_PACKAGE_FILES)
  if(file MATCHES "\\.ddeb$")
    execute_process(COMMAND sh ${CPACK_GANTRY_SOURCE_DIR}/packaging/deb/dbgsym-fixup.sh ${file}
                    RESULT_VARIABLE status)
    if(NOT status EQUAL 0)
      message(FATAL_ERROR "packaging/deb/dbgsym-fixup.sh ${file} failed (${status})")
    endif()
  endif()
endforeach()
