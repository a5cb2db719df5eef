# A program that uses an installed convmotion, as any project would:
#   cmake -S examples/consumer -B build-consumer -DCMAKE_PREFIX_PATH=<install prefix>
#   cmake --build build-consumer
# -DCONVMOTION_USE_STATIC_LIBS=ON links libconvmotion.a instead of libconvmotion.so.
cmake_minimum_required(VERSION 3.16)
project(convmotion_consumer LANGUAGES C CXX)

find_package(convmotion 0.1 CONFIG REQUIRED)

add_executable(forecast_csv forecast_csv.cpp)
target_compile_features(forecast_csv PRIVATE cxx_std_17)
target_link_libraries(forecast_csv PRIVATE convmotion::convmotion)

# The same through the C API, compiled as C.
add_executable(forecast_csv_c forecast_csv.c)
set_target_properties(forecast_csv_c PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
target_link_libraries(forecast_csv_c PRIVATE convmotion::convmotion)
