# Google Benchmark programs; figures go to docs/benchmarks.md with the machine.
add_executable(bench_sim bench_sim.cpp bench_main.cpp)
envrecon_target_settings(bench_sim)
target_link_libraries(bench_sim PRIVATE envrecon_sim benchmark::benchmark)

# bench_cgal_reference.cpp runs CGAL's region growing on the same sweep (the reference).
add_executable(bench_recon bench_recon.cpp bench_recon_cases.cpp bench_objects.cpp bench_cgal_reference.cpp bench_main.cpp)
envrecon_target_settings(bench_recon)
target_link_libraries(bench_recon PRIVATE envrecon_recon envrecon_sim benchmark::benchmark CGAL::CGAL)

add_executable(bench_hw bench_hw.cpp bench_main.cpp)
envrecon_target_settings(bench_hw)
target_link_libraries(bench_hw PRIVATE envrecon_hw benchmark::benchmark)
