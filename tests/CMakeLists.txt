# One test binary per area; tests mirror the source tree.
include(GoogleTest)
# The real reference data the tests read (SICK telegrams and captures,
# Willson's Tsai sets) are copied into tests/data/ with their provenance
# (tests/data/README.md): a clone needs nothing beside it.
set(ENVRECON_TEST_DATA "${CMAKE_CURRENT_SOURCE_DIR}/data")
function(envrecon_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PROPERTIES" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  envrecon_target_settings(${name})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    ENVRECON_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    ENVRECON_TEST_DATA="${ENVRECON_TEST_DATA}"
    ENVRECON_BINARY="$<TARGET_FILE:envrecon>")
  # Mesa's own allocations outlive its contexts: tests/lsan.supp says why.
  # intercept_tls_get_addr=0: clang 14's LeakSanitizer crashes at exit
  # ("Tracer caught signal 11") in a process whose libraries with dynamic
  # thread-local storage came by dlopen (OpenImageIO's, with the image
  # module, since the sanitizer build links --as-needed); scripts/test sets
  # it for everything else the tests start.
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600
                       ENVIRONMENT "LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/tests/lsan.supp:intercept_tls_get_addr=0" ${ARG_PROPERTIES})
endfunction()

envrecon_test(test_recon
  SOURCES recon/test_range_word.cpp recon/test_rig.cpp recon/test_dataset.cpp recon/test_json_regressions.cpp
          recon/test_segment.cpp recon/test_objects.cpp recon/test_object_mesh.cpp recon/test_sphere_mosaic.cpp recon/test_ply.cpp recon/test_cloud_io.cpp recon/test_tsai.cpp recon/test_planar_calib.cpp recon/test_mosaic.cpp recon/test_view_refine.cpp
          recon/test_plane.cpp recon/test_model_export.cpp recon/test_recon_files.cpp recon/test_registration.cpp recon/test_range_calib.cpp recon/test_scan3dtk.cpp recon/test_bag.cpp recon/test_memory.cpp
  DEPS envrecon_recon envrecon_sim envrecon_eval)
envrecon_test(test_sim
  SOURCES sim/test_raycast.cpp sim/test_laser.cpp sim/test_scene_io.cpp sim/test_webcam.cpp sim/test_robot.cpp sim/test_furniture.cpp
  DEPS envrecon_sim)
envrecon_test(test_hw SOURCES hw/test_lms2xx_frame.cpp hw/test_lms2xx.cpp hw/test_cola.cpp hw/test_tmcl_ptu.cpp hw/test_drivers.cpp hw/test_rig_file.cpp
  DEPS envrecon_hw envrecon_emu envrecon_sim)
envrecon_test(test_eval SOURCES eval/test_foreign_clouds.cpp eval/test_evaluate.cpp eval/test_sweep.cpp eval/test_figures.cpp eval/test_object_metrics.cpp eval/test_round_objects.cpp DEPS envrecon_eval envrecon_recon envrecon_sim)
# COST: ctest -j starts the costliest tests first. A clean clone (CI) has
# no timings of its own yet, and without these the end-to-end tests (the
# report's, 290 s under the sanitizers; the emulated acquisition's, 110 s)
# started last, on one core, while the other had nothing left to run.
envrecon_test(test_app SOURCES app/test_cli.cpp app/test_acquire.cpp app/test_sweep_cli.cpp app/test_report_cli.cpp DEPS envrecon_app opencv_core
  PROPERTIES COST 50)
add_dependencies(test_app envrecon)

# The SLURM backend against a real one-node cluster (Debian's slurm-wlm and
# munge), started before these tests and stopped after them, even when they
# fail, by scripts/slurm-cluster (ctest fixture "slurm").
set(ENVRECON_SLURM_DIR "${CMAKE_CURRENT_BINARY_DIR}/slurm-cluster")
add_test(NAME Slurm.ClusterStart COMMAND ${PROJECT_SOURCE_DIR}/scripts/slurm-cluster start ${ENVRECON_SLURM_DIR})
add_test(NAME Slurm.ClusterStop COMMAND ${PROJECT_SOURCE_DIR}/scripts/slurm-cluster stop ${ENVRECON_SLURM_DIR})
set_tests_properties(Slurm.ClusterStart PROPERTIES FIXTURES_SETUP slurm TIMEOUT 120)
set_tests_properties(Slurm.ClusterStop PROPERTIES FIXTURES_CLEANUP slurm TIMEOUT 120)
envrecon_test(test_slurm SOURCES app/test_sweep_slurm.cpp DEPS envrecon_app
  PROPERTIES FIXTURES_REQUIRED slurm ENVIRONMENT_MODIFICATION "SLURM_CONF=set:${ENVRECON_SLURM_DIR}/slurm.conf")
add_dependencies(test_slurm envrecon)

# The layering check (docs/architecture.md): no include climbs a layer, and
# app/ sees only the libraries' public API; its self-test makes sure it
# fails on each kind of violation.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME Layering.NoIncludeClimbsALayer COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/check-layers ${PROJECT_SOURCE_DIR})
add_test(NAME Layering.TheCheckFailsOnEachKindOfViolation COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/check-layers --self-test)

# The soak test (issue 22, docs/hardware.md): sweeps through the emulated
# scanner and stepper at the fault rates and at 4x them, a scanner reset and
# a re-plug in each, every line checked against envrecon simulate's. The
# documented benchmark runs it at 1000 lines against clean runs.
foreach(scale 1 4)
  add_test(NAME Soak.ThreeSweepsThroughTheEmulatorsAt${scale}xTheFaultRatesEqualSimulate
           COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/soak --lines 30 --runs 3 --scale ${scale}
                   --no-clean --replug-s 1 --envrecon $<TARGET_FILE:envrecon>)
  set_tests_properties(Soak.ThreeSweepsThroughTheEmulatorsAt${scale}xTheFaultRatesEqualSimulate PROPERTIES TIMEOUT 600 COST 40)
endforeach()
