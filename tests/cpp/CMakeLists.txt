find_package(GTest CONFIG REQUIRED)
include(GoogleTest)
file(GLOB FLEXARM_TEST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp")
add_executable(flexarm_tests ${FLEXARM_TEST_SOURCES})
target_link_libraries(flexarm_tests PRIVATE flexarm::flexarm GTest::gtest_main)
gtest_discover_tests(flexarm_tests DISCOVERY_TIMEOUT 60)
# test_derivatives.cpp checks the dual-number derivatives against complex-step
# through the library's internal templated pass (cpp/src/recursive_pass.hpp).
target_include_directories(flexarm_tests PRIVATE ${PROJECT_SOURCE_DIR}/cpp/src)
