cmake_minimum_required(VERSION 3.16)
project(pinbench CXX)
# built by run.sh (header-only Pinocchio from the pin wheel)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
set(urdfdom_headers_DIR "${CMAKE_CURRENT_SOURCE_DIR}/cmake-stubs" CACHE PATH "stub, see cmake-stubs/")
find_package(pinocchio 4.1 REQUIRED)
message(STATUS "pinocchio ${pinocchio_VERSION} from ${pinocchio_DIR}")

# (A) header-only, -march=native: every algorithm is compiled into the binary with native flags.
#     pinocchio::pinocchio_headers carries the BOOST_MPL_* / BOOST_FUSION_* definitions and include dirs,
#     and NOT PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION.
add_executable(bench_native_hdr EXCLUDE_FROM_ALL bench.cpp)
target_link_libraries(bench_native_hdr PRIVATE pinocchio::pinocchio_headers)
target_compile_options(bench_native_hdr PRIVATE -march=native)
target_compile_definitions(bench_native_hdr PRIVATE VARIANT="native_hdr")

# (B) linked against the wheel's precompiled libpinocchio_default.so (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION:
#     rnea/crba/... are extern templates resolved in the .so = the very code the Python bindings call).
#     No -march=native: the .so is built for baseline x86-64 (SSE2, 16-byte Eigen alignment) and mixing
#     alignments across that ABI boundary is unsupported (pinocchio issue #2434).
add_executable(bench_generic_lib EXCLUDE_FROM_ALL bench.cpp)
target_link_libraries(bench_generic_lib PRIVATE pinocchio::pinocchio_default)
target_compile_definitions(bench_generic_lib PRIVATE VARIANT="generic_lib")

# (C) header-only without -march=native (isolates the effect of -march=native vs. inlining/compiler).
add_executable(bench_generic_hdr bench.cpp)
target_link_libraries(bench_generic_hdr PRIVATE pinocchio::pinocchio_headers)
target_compile_definitions(bench_generic_hdr PRIVATE VARIANT="generic_hdr")

# (X) UNSAFE on purpose, not built by default (make bench_native_lib_UNSAFE): -march=native + precompiled .so.
#     EIGEN_MAX_STATIC_ALIGN_BYTES 64 vs 16 in the .so -> different Data layout; it aborts with boost::bad_get in crba.
add_executable(bench_native_lib_UNSAFE EXCLUDE_FROM_ALL bench.cpp)
target_link_libraries(bench_native_lib_UNSAFE PRIVATE pinocchio::pinocchio_default)
target_compile_options(bench_native_lib_UNSAFE PRIVATE -march=native)
target_compile_definitions(bench_native_lib_UNSAFE PRIVATE VARIANT="native_lib_UNSAFE")
