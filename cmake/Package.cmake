# Install rules and the Debian package. `cpack -G DEB` in the build folder writes
#   gantryd_<version>_<arch>.deb: the programs (stripped), the unit, the sysusers entry, the can0
#   network files, the configuration (a conffile), the manual pages and the documentation an
#   operator needs;
#   gantryd-dbgsym_<version>_<arch>.ddeb: the programs' debug symbols.
# The maintainer scripts, copyright and changelog are in packaging/deb, the manual pages in
# packaging/man (docs/operations.md: installing, upgrading, removing). The package is native (its
# version has no Debian revision): this repository is its upstream.
include(GNUInstallDirs)

# dpkg wants directories 0755 whatever the umask of the user who runs cpack.
set(CMAKE_INSTALL_DEFAULT_DIRECTORY_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ
                                                GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)

install(FILES systemd/gantryd.service DESTINATION lib/systemd/system)
# Orders the unit after the CAN interface's device; a site on another interface replaces this
# file by one of the same name in /etc/systemd/system/gantryd.service.d/ (docs/operations.md).
install(FILES systemd/can-interface.conf DESTINATION lib/systemd/system/gantryd.service.d)
install(FILES systemd/gantryd.sysusers DESTINATION lib/sysusers.d RENAME gantryd.conf)
install(FILES systemd/80-can0.network systemd/80-can0.link DESTINATION lib/systemd/network)
# Shipped 0644 root:root; the postinst registers root:gantryd 0640 with dpkg-statoverride, which
# dpkg then applies to every later unpack of the file (packaging/deb/postinst).
install(FILES systemd/gantryd.toml DESTINATION /etc/gantryd)

# What the unit's Documentation= and the manual pages point at.
install(FILES docs/configuration.md docs/job-protocol.md docs/job-file.md docs/operations.md
              docs/faults.md docs/security.md docs/canopen.md docs/gantryd.dbc
              packaging/deb/copyright
        DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES examples/demo.toml examples/pick-and-place.toml examples/gantry-sim.eds
        DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples)

# Debian wants the changelog and the manual pages compressed with gzip -9, without the name and
# time stamp (-n), so that the same sources give the same package.
set(gantry_gzipped)
function(gantry_gzip source output)
  add_custom_command(
    OUTPUT ${output}
    COMMAND gzip -9nc ${source} > ${output}
    DEPENDS ${source}
    COMMENT "gzip -9n ${source}"
    VERBATIM)
  set(gantry_gzipped ${gantry_gzipped} ${output} PARENT_SCOPE)
endfunction()
set(gantry_pkg_dir ${CMAKE_BINARY_DIR}/packaging)
file(MAKE_DIRECTORY ${gantry_pkg_dir}/man)
gantry_gzip(${PROJECT_SOURCE_DIR}/packaging/deb/changelog ${gantry_pkg_dir}/changelog.gz)
foreach(program gantryd gantryctl gantry-sim)
  gantry_gzip(${PROJECT_SOURCE_DIR}/packaging/man/${program}.1 ${gantry_pkg_dir}/man/${program}.1.gz)
  install(FILES ${gantry_pkg_dir}/man/${program}.1.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
endforeach()
add_custom_target(gantry_package_files ALL DEPENDS ${gantry_gzipped})
install(FILES ${gantry_pkg_dir}/changelog.gz DESTINATION ${CMAKE_INSTALL_DOCDIR})

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME gantryd)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(GANTRY_DEB_MAINTAINER "gantryd maintainers <gantryd@example.org>"
    CACHE STRING "The Maintainer field of the Debian package (Name <address>)")
set(CPACK_PACKAGE_CONTACT "${GANTRY_DEB_MAINTAINER}")
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "${GANTRY_DEB_MAINTAINER}")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "real-time continuous-jerk setpoint streamer for CANopen gantry drives")
# Debian's extended description (cpack puts the summary above it and indents each line by one
# space; a line "." is a paragraph break).
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
    "gantryd drives the axes of a Cartesian gantry robot through CANopen CiA 402
drives in cyclic synchronous position mode on SocketCAN. Jobs (via points,
velocity, acceleration and jerk limits, an interpolation method) arrive over
the CAN bus or a local socket; gantryd times each one optimally under those
limits with a jerk that is continuous through every via point, and a
SCHED_FIFO loop streams its setpoints to the drives.
.
The package holds the daemon gantryd (a systemd service that the installation
neither enables nor starts), the command-line client gantryctl, the drive
simulator gantry-sim, the example configuration /etc/gantryd/gantryd.toml and
systemd-networkd files for can0.")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# The postinst runs systemd-sysusers, which the first three provide (with or without systemd as
# PID 1); python3 runs the plot script below.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "systemd | systemd-standalone-sysusers | systemd-sysusers, python3")
# gantryctl trace --plot runs /usr/share/gantryd/plot_run.py, which draws with matplotlib; the
# CSV needs neither, so matplotlib is only recommended.
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "python3-matplotlib")
# The programs go in stripped, their symbols in gantryd-dbgsym_<version>_<arch>.ddeb under
# /usr/lib/debug/.build-id (gdb finds them by the programs' build ids). It needs a build with -g
# (RelWithDebInfo, the default). cpack's .ddeb is mended after packing (cmake/PackageDbgsym.cmake).
set(CPACK_DEBIAN_DEBUGINFO_PACKAGE ON)
set(CPACK_GANTRY_SOURCE_DIR ${PROJECT_SOURCE_DIR})
set(CPACK_POST_BUILD_SCRIPTS ${PROJECT_SOURCE_DIR}/cmake/PackageDbgsym.cmake)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${PROJECT_SOURCE_DIR}/packaging/deb/conffiles ${PROJECT_SOURCE_DIR}/packaging/deb/postinst
    ${PROJECT_SOURCE_DIR}/packaging/deb/prerm ${PROJECT_SOURCE_DIR}/packaging/deb/postrm)
# Scripts 0755 and the other control files 0644, whatever their mode in the checkout.
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)
include(CPack)
