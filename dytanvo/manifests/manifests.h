// Tensor manifests (state-dict name -> shape) of the networks, generated from the layer tables
// of the specification (matching-pwc.md §3/§6.4/§7/§9, pose-voflowres.md §2.2/§4, segnet.md §7,
// midas.md §4). Entries marked `required = false` are present in released files but not read
// by the network (dead or unused modules, BatchNorm batch counters).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/weights/weight_store.h"

namespace dytanvo::manifests {

using weights::ExpectedTensor;

std::vector<ExpectedTensor> pwc();     // PWC-DC matcher, bare keys (flownet.pkl)
std::vector<ExpectedTensor> pose();    // VOFlowRes pose network, bare keys (posenet.pkl)
std::vector<ExpectedTensor> vonet();   // both, behind "flowNet." / "flowPoseNet." (vonet_ft.pkl)
enum class SegnetVariant { SceneFlow, Kitti };  // segnet-sf.pth (exp_unc) / segnet-kitti.pth
std::vector<ExpectedTensor> segnet(SegnetVariant variant);
std::vector<ExpectedTensor> midas();   // MiDaS v2.1 large (midas_v21_384.pt)

// Entries a released file of `model` holds beside its manifest that the network ignores, as the
// reference does: SegNet's alias spellings of shared modules (f_modules.*, p_modules.*,
// fuse_modules.*, oor_modules.*, dcN_conv.*; segnet.md §7.1), its detection branch det.* (§7.7),
// its input means mean_L.* / mean_R.* and iteration count. None for the other models.
bool is_ignored_extra(std::string_view model, std::string_view name);

// "pwc", "pose", "vonet", "segnet", "segnet-kitti", "midas"; nullopt for anything else.
std::optional<std::vector<ExpectedTensor>> by_model_name(std::string_view model);
std::vector<std::string> model_names();

// The released network a file holds (a model name above), where it fits one manifest whole.
std::optional<std::string> identify(const weights::WeightStore& store);
// What a model name's file is, for messages: "pose-network file (posenet.pkl)".
std::string describe_model(std::string_view model);
// store.check(manifest, network_name), and where the file is another released network's, a
// first line saying so ("this is a pose-network file (posenet.pkl), not ...").
void check_network(const weights::WeightStore& store, const std::vector<ExpectedTensor>& manifest,
                   std::string_view network_name);

// np.asarray(mean_L).mean(0) (or mean_R) of a SegNet checkpoint: its rows stored as
// `<name>.0`, `<name>.1`, ... (a list mixing Python and NumPy rows) or as one [rows, 3] tensor.
std::array<double, 3> segnet_input_mean(const weights::WeightStore& store, const std::string& name);

// Learnable parameters: every element except BatchNorm running statistics and counters.
int64_t parameter_count(const std::vector<ExpectedTensor>& manifest, bool required_only = false);
int64_t element_count(const ExpectedTensor& t);
bool is_batchnorm_buffer(std::string_view name);

}  // namespace dytanvo::manifests
