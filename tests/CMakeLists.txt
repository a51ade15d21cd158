find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(granulate_tests
  test_contact_law.cpp test_impacts.cpp test_friction.cpp test_energy.cpp test_neighbor.cpp
  test_mesh.cpp test_config.cpp test_determinism.cpp test_safety.cpp test_cli.cpp test_pbm.cpp test_pbm2d.cpp
  test_wet_physics.cpp test_scale.cpp test_wet_dem.cpp test_hardening.cpp test_particle_files.cpp test_engine_seams.cpp test_coupling.cpp test_coupled.cpp)
target_link_libraries(granulate_tests PRIVATE granulate_dem granulate_pbm granulate_coupling GTest::gtest_main)
target_compile_definitions(granulate_tests PRIVATE GRANULATE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  GRANULATE_BINARY="$<TARGET_FILE:granulate>")
add_dependencies(granulate_tests granulate)
# Tests share the CI machine's two cores with each other (ctest -j2) and with other work: OpenMP threads that
# spin at barriers while their partner is descheduled made a two-thread DEM test ten times slower there, so
# the waiting threads sleep (OMP_WAIT_POLICY=PASSIVE). The timeout only guards against a hang; the sanitizer
# build runs 10-20 times slower and gets a longer one.
if(GRANULATE_SANITIZE)
  set(GRANULATE_TEST_TIMEOUT 900)
else()
  set(GRANULATE_TEST_TIMEOUT 300)
endif()
gtest_discover_tests(granulate_tests DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT ${GRANULATE_TEST_TIMEOUT} ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")
