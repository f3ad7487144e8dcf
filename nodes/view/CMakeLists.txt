# pom_view: the memory in the browser. The page (web/) is found at <data dir>/view: the build
# links build/share/pom/view to web/, an install copies it.
add_library(pom_view_core STATIC view_model.cpp view_http.cpp)
target_include_directories(pom_view_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pom_view_core PUBLIC pom_memory pom_io PRIVATE PkgConfig::HTTPLIB
                      pom_warnings)
add_executable(pom_view main.cpp)
target_link_libraries(pom_view PRIVATE pom_view_core pom_node_common pom_warnings)
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/web ${CMAKE_BINARY_DIR}/${POM_DATA_SUBDIR}/view
     SYMBOLIC)
install(TARGETS pom_view RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY web/ DESTINATION ${POM_DATA_SUBDIR}/view)
