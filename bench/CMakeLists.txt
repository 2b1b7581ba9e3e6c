# Google Benchmark programs; figures go to docs/benchmarks.md with the machine.
add_executable(bench_sim bench_sim.cpp)
envrecon_target_settings(bench_sim)
target_link_libraries(bench_sim PRIVATE envrecon_sim benchmark::benchmark)

add_executable(bench_recon bench_recon.cpp)
envrecon_target_settings(bench_recon)
target_link_libraries(bench_recon PRIVATE envrecon_recon envrecon_sim benchmark::benchmark)
