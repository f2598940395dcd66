# The learned PRA's LibTorch side (planning/LEARNED_PRA.md): the network for training and
# single-sample inference (ahead_pra_torch, also `ahead bench pra --vs-libtorch`'s
# reference) and the training tool (bin/pra_train). Built with -DAHEAD_WITH_TORCH=ON.
# GLOBAL: `ahead` (tools/) links ahead_pra_torch too and needs Torch's imported targets.
find_package(Torch REQUIRED GLOBAL)

add_library(ahead_pra_torch STATIC torch_pra_net.cpp)
# SYSTEM: Torch's headers are not warning-clean under the project's -Wshadow.
target_include_directories(ahead_pra_torch SYSTEM PUBLIC ${TORCH_INCLUDE_DIRS})
target_link_libraries(ahead_pra_torch PUBLIC ahead_planning ${TORCH_LIBRARIES} PRIVATE ahead_warnings)

add_executable(pra_train main.cpp)
target_link_libraries(pra_train PRIVATE ahead_pra_torch CLI11::CLI11 nlohmann_json::nlohmann_json ahead_warnings)
