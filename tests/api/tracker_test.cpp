// The public API (include/dytanvo/dytanvo.h) on the n448 network fixture: a Tracker on a device the
// application created gives the same motions as one on its own device and leaves that device as it
// found it (the application's validation layer sees every object of ours destroyed); misuse is a
// Configuration error naming what was expected; poses accumulate the motions.
#include <gtest/gtest.h>
#include <vulkan/vulkan.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <dytanvo/dytanvo.h>
#include <dytanvo/vulkan.h>

#include "dytanvo/eval/geometry.h"

namespace {

namespace fs = std::filesystem;
const fs::path kFixture = fs::path(DYTANVO_NETWORK_FIXTURE_DIR) / "n448";

std::vector<cv::Mat> fixture_frames() {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(kFixture / "frames")) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::vector<cv::Mat> frames;
  for (const auto& f : files) frames.push_back(cv::imread(f.string()));
  return frames;
}

dytanvo::Config fixture_config() {
  std::ifstream in(kFixture / "fixture.json");
  const auto meta = nlohmann::json::parse(in);
  const auto& k = meta["intrinsics_raw"];
  dytanvo::Config c;
  c.vo_weights = (kFixture / "vonet.safetensors").string();
  c.validation = true;
  c.intrinsics.fx = k["fx"].get<double>();
  c.intrinsics.fy = k["fy"].get<double>();
  c.intrinsics.cx = k["cx"].get<double>();
  c.intrinsics.cy = k["cy"].get<double>();
  return c;
}

dytanvo::ImageView view(const cv::Mat& m) { return {m.data, m.cols, m.rows, m.step}; }

std::vector<std::array<float, 6>> track_all(dytanvo::Tracker& t, const std::vector<cv::Mat>& frames) {
  std::vector<std::array<float, 6>> motions;
  for (const auto& f : frames) {
    const auto r = t.track(view(f));
    if (r.has_motion) motions.push_back(r.motion);
  }
  return motions;
}

// The application's side: an instance with the validation layer (when installed) counting its
// messages, lavapipe or the first device, one compute queue.
struct ApplicationDevice {
  VkInstance instance = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
  VkPhysicalDevice physical = VK_NULL_HANDLE;
  VkDevice device = VK_NULL_HANDLE;
  VkQueue queue = VK_NULL_HANDLE;
  uint32_t family = 0;
  int messages = 0;

  static VKAPI_ATTR VkBool32 VKAPI_CALL on_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                   VkDebugUtilsMessageTypeFlagsEXT,
                                                   const VkDebugUtilsMessengerCallbackDataEXT* data, void* self) {
    if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
      static_cast<ApplicationDevice*>(self)->messages++;
      ADD_FAILURE() << "validation: " << (data && data->pMessage ? data->pMessage : "");
    }
    return VK_FALSE;
  }

  ApplicationDevice() {
    uint32_t n = 0;
    vkEnumerateInstanceLayerProperties(&n, nullptr);
    std::vector<VkLayerProperties> layers(n);
    vkEnumerateInstanceLayerProperties(&n, layers.data());
    const char* layer = "VK_LAYER_KHRONOS_validation";
    const bool validation = std::any_of(layers.begin(), layers.end(),
                                        [&](const auto& l) { return std::strcmp(l.layerName, layer) == 0; });
    const char* extension = VK_EXT_DEBUG_UTILS_EXTENSION_NAME;
    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.apiVersion = VK_API_VERSION_1_1;
    VkInstanceCreateInfo ci{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
    ci.pApplicationInfo = &app;
    ci.enabledLayerCount = validation ? 1 : 0;
    ci.ppEnabledLayerNames = &layer;
    ci.enabledExtensionCount = validation ? 1 : 0;
    ci.ppEnabledExtensionNames = &extension;
    EXPECT_EQ(vkCreateInstance(&ci, nullptr, &instance), VK_SUCCESS);
    if (validation) {
      VkDebugUtilsMessengerCreateInfoEXT mi{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
      mi.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
      mi.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT;
      mi.pfnUserCallback = &on_message;
      mi.pUserData = this;
      auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
          vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT"));
      EXPECT_EQ(create(instance, &mi, nullptr, &messenger), VK_SUCCESS);
    }
    uint32_t count = 1;
    vkEnumeratePhysicalDevices(instance, &count, &physical);  // VK_INCOMPLETE with several: the first
    uint32_t families = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(physical, &families, nullptr);
    std::vector<VkQueueFamilyProperties> props(families);
    vkGetPhysicalDeviceQueueFamilyProperties(physical, &families, props.data());
    while (family < families && !(props[family].queueFlags & VK_QUEUE_COMPUTE_BIT)) ++family;
    const float priority = 1;
    VkDeviceQueueCreateInfo qi{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    qi.queueFamilyIndex = family;
    qi.queueCount = 1;
    qi.pQueuePriorities = &priority;
    VkDeviceCreateInfo di{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
    di.queueCreateInfoCount = 1;
    di.pQueueCreateInfos = &qi;
    EXPECT_EQ(vkCreateDevice(physical, &di, nullptr, &device), VK_SUCCESS);
    vkGetDeviceQueue(device, family, 0, &queue);
  }
  ~ApplicationDevice() {
    vkDestroyDevice(device, nullptr);  // the layer reports any object of the tracker's left on it
    if (messenger)
      reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
          vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT"))(instance, messenger, nullptr);
    vkDestroyInstance(instance, nullptr);
  }
  dytanvo::SharedDevice shared() const { return {instance, physical, device, family, queue}; }
};

TEST(Tracker, OnTheApplicationsDeviceGivesTheMotionsOfItsOwnDevice) {
  const auto frames = fixture_frames();
  ASSERT_GE(frames.size(), 2u);
  dytanvo::Tracker own(fixture_config());
  const auto want = track_all(own, frames);
  EXPECT_EQ(own.validation_messages(), 0u);
  {
    ApplicationDevice app;
    {
      dytanvo::Tracker shared(fixture_config(), app.shared());
      EXPECT_EQ(track_all(shared, frames), want);
    }
    // The device is the application's still: it works after the tracker is gone.
    EXPECT_EQ(vkDeviceWaitIdle(app.device), VK_SUCCESS);
    VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    bi.size = 256;
    bi.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
    VkBuffer buffer = VK_NULL_HANDLE;
    EXPECT_EQ(vkCreateBuffer(app.device, &bi, nullptr, &buffer), VK_SUCCESS);
    vkDestroyBuffer(app.device, buffer, nullptr);
    EXPECT_EQ(app.messages, 0);
  }
}

// The application's copy of a DeviceArray: its own host-visible buffer, one vkCmdCopyBuffer.
std::vector<float> read_device_array(const ApplicationDevice& app, const dytanvo::DeviceArray& a) {
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.size = a.bytes;
  bi.usage = VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  VkBuffer dst = VK_NULL_HANDLE;
  EXPECT_EQ(vkCreateBuffer(app.device, &bi, nullptr, &dst), VK_SUCCESS);
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(app.device, dst, &req);
  VkPhysicalDeviceMemoryProperties props;
  vkGetPhysicalDeviceMemoryProperties(app.physical, &props);
  const VkMemoryPropertyFlags want = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  uint32_t type = 0;
  while (type < props.memoryTypeCount &&
         !((req.memoryTypeBits >> type & 1) && (props.memoryTypes[type].propertyFlags & want) == want))
    ++type;
  VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  ai.allocationSize = req.size;
  ai.memoryTypeIndex = type;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  EXPECT_EQ(vkAllocateMemory(app.device, &ai, nullptr, &memory), VK_SUCCESS);
  vkBindBufferMemory(app.device, dst, memory, 0);
  VkCommandPoolCreateInfo pi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pi.queueFamilyIndex = app.family;
  VkCommandPool pool = VK_NULL_HANDLE;
  vkCreateCommandPool(app.device, &pi, nullptr, &pool);
  VkCommandBufferAllocateInfo cai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  cai.commandPool = pool;
  cai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  cai.commandBufferCount = 1;
  VkCommandBuffer cb = VK_NULL_HANDLE;
  vkAllocateCommandBuffers(app.device, &cai, &cb);
  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  vkBeginCommandBuffer(cb, &begin);
  const VkBufferCopy region{a.offset, 0, a.bytes};
  vkCmdCopyBuffer(cb, a.buffer, dst, 1, &region);
  VkMemoryBarrier barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  barrier.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
  barrier.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &barrier, 0, nullptr, 0,
                       nullptr);
  vkEndCommandBuffer(cb);
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cb;
  EXPECT_EQ(vkQueueSubmit(app.queue, 1, &si, VK_NULL_HANDLE), VK_SUCCESS);
  vkQueueWaitIdle(app.queue);
  void* mapped = nullptr;
  vkMapMemory(app.device, memory, 0, a.bytes, 0, &mapped);
  std::vector<float> out(a.bytes / sizeof(float));
  std::memcpy(out.data(), mapped, a.bytes);
  vkUnmapMemory(app.device, memory);
  vkDestroyCommandPool(app.device, pool, nullptr);
  vkDestroyBuffer(app.device, dst, nullptr);
  vkFreeMemory(app.device, memory, nullptr);
  return out;
}

TEST(Tracker, TheApplicationReadsFlowAndMaskInTheTrackersDeviceBuffers) {
  const auto frames = fixture_frames();
  ApplicationDevice app;
  auto config = fixture_config();
  config.want_flow = config.want_mask = true;
  dytanvo::Tracker tracker(config, app.shared());
  EXPECT_THROW(dytanvo::device_flow(tracker), dytanvo::Error);  // no pair yet
  tracker.track(view(frames[0]));
  const dytanvo::TrackResult r = tracker.track(view(frames[1]));
  const dytanvo::DeviceArray flow = dytanvo::device_flow(tracker), mask = dytanvo::device_mask(tracker);
  const int64_t h = r.mask.shape[0], w = r.mask.shape[1];
  ASSERT_EQ(flow.shape, (std::vector<int64_t>{2, h, w}));
  ASSERT_EQ(mask.shape, (std::vector<int64_t>{h, w}));
  ASSERT_FALSE(flow.fp16);
  const auto device_flow = read_device_array(app, flow), device_mask = read_device_array(app, mask);
  ASSERT_EQ(device_flow.size(), size_t(2 * h * w));
  EXPECT_EQ(device_mask, r.mask.data);  // the cow mask the pose pass read
  size_t masked = 0;
  for (int64_t y = 0; y < h; ++y)
    for (int64_t x = 0; x < w; ++x)
      for (int c = 0; c < 2; ++c) {
        // The host copy is the pose network's input: the flow x 20 where the mask is 0, else 0.
        const float m = device_mask[y * w + x];
        masked += m > 0;
        ASSERT_EQ(r.flow.data[(y * w + x) * 2 + c], device_flow[(c * h + y) * w + x] * 20.0f * (1.0f - m))
            << "at " << y << "," << x << "," << c;
      }
  EXPECT_GT(masked, 0u);
  EXPECT_LT(masked, size_t(2 * h * w));
}

TEST(Tracker, PosesAccumulateTheMotionsAndResetStartsOver) {
  const auto frames = fixture_frames();
  dytanvo::Tracker t(fixture_config());
  std::vector<dytanvo::Motion> motions;
  for (const auto& f : frames) {
    const auto r = t.track(view(f));
    if (r.has_motion) motions.push_back(dytanvo::Motion(Eigen::Map<const Eigen::Matrix<float, 6, 1>>(r.motion.data())));
  }
  EXPECT_EQ(t.validation_messages(), 0u);
  const auto want = dytanvo::compose_trajectory(motions);
  const auto got = t.trajectory();
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < got.size(); ++i)
    for (int j = 0; j < 3; ++j) EXPECT_EQ(got[i].position[j], want[i].position[j]) << "pose " << i;
  const auto first = motions;
  t.reset();
  EXPECT_EQ(t.frames(), 0u);
  EXPECT_EQ(track_all(t, frames).front(), (std::array<float, 6>{first[0][0], first[0][1], first[0][2], first[0][3],
                                                                first[0][4], first[0][5]}));
}

void expect_configuration_error(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no error; expected one naming " << needle;
  } catch (const dytanvo::Error& e) {
    EXPECT_EQ(e.kind(), dytanvo::Error::Kind::Configuration) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(Tracker, MisuseIsAConfigurationErrorNamingWhatWasExpected) {
  auto c = fixture_config();
  c.iterations = 2;
  expect_configuration_error([&] { dytanvo::Tracker t(c); }, "--seg-weights and --midas-weights");
  c = fixture_config();
  c.height = 500;
  expect_configuration_error([&] { dytanvo::Tracker t(c); }, "height of 320, 384, 448 or 512");
  c = fixture_config();
  c.flow_weights = c.vo_weights;
  expect_configuration_error([&] { dytanvo::Tracker t(c); }, "--vo-weights replaces");

  const auto frames = fixture_frames();
  dytanvo::Tracker t(fixture_config());
  expect_configuration_error([&] { t.track({}); }, "empty image");
  expect_configuration_error([&] { t.track({frames[0].data, frames[0].cols, frames[0].rows, 5}); }, "row_bytes 5");
  t.track(view(frames[0]));
  const cv::Mat half = frames[1](cv::Rect(0, 0, frames[1].cols / 2, frames[1].rows / 2));
  expect_configuration_error([&] { t.track(view(half)); }, "but the sequence's frames are");
  EXPECT_EQ(t.frames(), 1u);  // the refused frame left the sequence as it was
}

TEST(Tracker, AMissingCheckpointIsARuntimeErrorNamingTheFile) {
  auto c = fixture_config();
  c.vo_weights = "/nonexistent/vonet.safetensors";
  try {
    dytanvo::Tracker t(c);
    ADD_FAILURE() << "no error";
  } catch (const dytanvo::Error& e) {
    EXPECT_EQ(e.kind(), dytanvo::Error::Kind::Runtime);
    EXPECT_NE(std::string(e.what()).find("/nonexistent/vonet.safetensors"), std::string::npos) << e.what();
  }
}

}  // namespace
