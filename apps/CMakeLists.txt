add_executable(keypose main.cpp cmd_devices.cpp cmd_bench.cpp)
target_link_libraries(keypose PRIVATE keypose_engine CLI11::CLI11 nlohmann_json::nlohmann_json)
