# `cmake --install <build> [--prefix P]`: public headers, libconvmotion.so.<SOVERSION> and
# libconvmotion.a, the CMake package (convmotionConfig.cmake, convmotionConfigVersion.cmake,
# one targets file per library) and convmotion.pc. Consumers: docs/API.md.
include(CMakePackageConfigHelpers)

set(CONVMOTION_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/convmotion)

install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/convmotion DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.h" PATTERN "*.hpp")
install(TARGETS convmotion_shared EXPORT convmotionTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS convmotion EXPORT convmotionStaticTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
# Separate files so a consumer of the shared library never needs the static one's
# dependencies: the config includes the static targets only when asked to.
install(EXPORT convmotionTargets NAMESPACE convmotion:: DESTINATION ${CONVMOTION_CMAKE_DIR})
install(EXPORT convmotionStaticTargets NAMESPACE convmotion:: DESTINATION ${CONVMOTION_CMAKE_DIR})

configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/convmotionConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/convmotionConfig.cmake INSTALL_DESTINATION ${CONVMOTION_CMAKE_DIR})
# Matches the soname policy: before 1.0 only the same minor version is compatible.
if(PROJECT_VERSION_MAJOR EQUAL 0)
  set(CONVMOTION_COMPATIBILITY SameMinorVersion)
else()
  set(CONVMOTION_COMPATIBILITY SameMajorVersion)
endif()
write_basic_package_version_file(${PROJECT_BINARY_DIR}/convmotionConfigVersion.cmake
                                 COMPATIBILITY ${CONVMOTION_COMPATIBILITY})
install(FILES ${PROJECT_BINARY_DIR}/convmotionConfig.cmake ${PROJECT_BINARY_DIR}/convmotionConfigVersion.cmake
        DESTINATION ${CONVMOTION_CMAKE_DIR})

# pkg-config: relocatable (paths relative to ${pcfiledir}) so `--prefix` at install time works.
# The static library's link line (Libs.private, used by `pkg-config --static`) carries zlib
# as found here and the C++ runtime, which a C program linking it statically needs.
set(CONVMOTION_PC_DIR ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
file(RELATIVE_PATH CONVMOTION_PC_PREFIX /root/${CONVMOTION_PC_DIR} /root)
string(REGEX REPLACE "/$" "" CONVMOTION_PC_PREFIX "${CONVMOTION_PC_PREFIX}")
foreach(kind LIBDIR INCLUDEDIR)
  if(IS_ABSOLUTE "${CMAKE_INSTALL_${kind}}")
    set(CONVMOTION_PC_${kind} "${CMAKE_INSTALL_${kind}}")
  else()
    set(CONVMOTION_PC_${kind} "\${prefix}/${CMAKE_INSTALL_${kind}}")
  endif()
endforeach()
list(JOIN ZLIB_LDFLAGS " " _convmotion_zlib_ldflags)  # gzip pose files
set(CONVMOTION_PC_LIBS_PRIVATE "${_convmotion_zlib_ldflags} -pthread -lstdc++ -lm")
configure_file(${PROJECT_SOURCE_DIR}/cmake/convmotion.pc.in ${PROJECT_BINARY_DIR}/convmotion.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/convmotion.pc DESTINATION ${CONVMOTION_PC_DIR})

# share/convmotion: the shipped models and the skeletons, where data_dir() looks for them.
file(GLOB CONVMOTION_SHIPPED_MODELS ${PROJECT_SOURCE_DIR}/weights/*.safetensors)
install(FILES ${CONVMOTION_SHIPPED_MODELS} ${PROJECT_SOURCE_DIR}/data/skeletons.json
        DESTINATION ${CMAKE_INSTALL_DATADIR}/convmotion)

if(TARGET motionpred)
  install(TARGETS motionpred RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
