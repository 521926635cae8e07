// hoifit's Vulkan compute runtime (see context.hpp): instance and device set-up, buffers,
// pipelines and the command recorder.
#include "vulkan/context.hpp"

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <sstream>
#include <utility>

#include "vulkan/spirv_registry.hpp"

namespace hoifit::vk {
namespace {

std::atomic<uint64_t> g_validation_messages{0};

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";
constexpr const char* kNoDriverHint =
    "install mesa-vulkan-drivers (lavapipe, CPU) or your GPU's Vulkan driver, or use "
    "--backend cpu";

// A recorder's descriptor sets come from pools of this size; a recording that needs more
// takes (and keeps for later recordings) another pool. A pipeline's set must fit in one.
constexpr uint32_t kSetsPerPool = 512;
constexpr uint32_t kDescriptorsPerPool = 8 * kSetsPerPool;
constexpr uint32_t kQueriesPerPool = 64;  // timestamps; more pools as a recording needs
constexpr uint64_t kSubmitTimeoutNs = 10ull * 60 * 1000 * 1000 * 1000;  // 10 minutes

// The name of a VkResult, e.g. "VK_ERROR_DEVICE_LOST".
std::string result_string(VkResult result) {
  switch (result) {
    // clang-format off
#define HOIFIT_RESULT(name) case name: return #name;
    // clang-format on
    HOIFIT_RESULT(VK_SUCCESS)
    HOIFIT_RESULT(VK_NOT_READY)
    HOIFIT_RESULT(VK_TIMEOUT)
    HOIFIT_RESULT(VK_INCOMPLETE)
    HOIFIT_RESULT(VK_ERROR_OUT_OF_HOST_MEMORY)
    HOIFIT_RESULT(VK_ERROR_OUT_OF_DEVICE_MEMORY)
    HOIFIT_RESULT(VK_ERROR_INITIALIZATION_FAILED)
    HOIFIT_RESULT(VK_ERROR_DEVICE_LOST)
    HOIFIT_RESULT(VK_ERROR_MEMORY_MAP_FAILED)
    HOIFIT_RESULT(VK_ERROR_LAYER_NOT_PRESENT)
    HOIFIT_RESULT(VK_ERROR_EXTENSION_NOT_PRESENT)
    HOIFIT_RESULT(VK_ERROR_FEATURE_NOT_PRESENT)
    HOIFIT_RESULT(VK_ERROR_INCOMPATIBLE_DRIVER)
    HOIFIT_RESULT(VK_ERROR_TOO_MANY_OBJECTS)
    HOIFIT_RESULT(VK_ERROR_OUT_OF_POOL_MEMORY)
    HOIFIT_RESULT(VK_ERROR_UNKNOWN)
#undef HOIFIT_RESULT
    default:
      return "VkResult " + std::to_string(static_cast<int>(result));
  }
}

// The Error for a Vulkan call `what` that returned `result` on the device named `device`.
Error vulkan_error(VkResult result, const std::string& what, const std::string& device) {
  switch (result) {
    case VK_ERROR_OUT_OF_HOST_MEMORY:
      return Error(ErrorKind::OutOfMemory, "out of host memory in " + what + " on " + device);
    case VK_ERROR_OUT_OF_DEVICE_MEMORY:
      return Error(ErrorKind::OutOfMemory, "out of device memory in " + what + " on " + device +
                                               "; try a smaller batch, or --backend cpu");
    case VK_ERROR_DEVICE_LOST:
      return Error(ErrorKind::DeviceLost,
                   "Vulkan device lost on " + device + " during " + what +
                       " (driver reset, GPU hang or crash); try --backend cpu");
    default:
      return internal_error(what + " failed on " + device + ": " + result_string(result));
  }
}

void check(VkResult result, const std::string& what, const std::string& device) {
  if (result != VK_SUCCESS) throw vulkan_error(result, what, device);
}

std::string mib(uint64_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f MiB", static_cast<double>(bytes) / (1 << 20));
  return text;
}

const char* memory_name(Memory memory) {
  switch (memory) {
    case Memory::Device:
      return "Memory::Device";
    case Memory::Upload:
      return "Memory::Upload";
    case Memory::Readback:
      return "Memory::Readback";
  }
  return "Memory::?";
}

// An environment variable, nullptr when unset or empty.
const char* environment(const char* name) {
  const char* value = std::getenv(name);
  return value && *value ? value : nullptr;
}

// ContextOptions::validation resolved against HOIFIT_VALIDATION: 0 off, 1 on, 2 sync.
int validation_level(int option) {
  if (option >= 0 && option <= 2) return option;
  if (option != -1)
    throw bad_input("validation must be -1 (environment), 0, 1 or 2, got " +
                    std::to_string(option));
  const char* value = environment("HOIFIT_VALIDATION");
  if (!value || std::strcmp(value, "0") == 0) return 0;
  if (std::strcmp(value, "1") == 0) return 1;
  if (std::strcmp(value, "sync") == 0) return 2;
  throw bad_input(std::string("HOIFIT_VALIDATION must be 0, 1 or sync, got '") + value + "'");
}

// ---------------------------------------------------------------------------------------
// Instance
// ---------------------------------------------------------------------------------------

// The messenger is created for warnings and errors only (loader and layer INFO/VERBOSE
// chatter never arrives here), so every call counts. `user` is the context's counter.
VKAPI_ATTR VkBool32 VKAPI_CALL on_validation_message(
    VkDebugUtilsMessageSeverityFlagBitsEXT severity, VkDebugUtilsMessageTypeFlagsEXT,
    const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  ++*static_cast<std::atomic<uint64_t>*>(user);
  ++g_validation_messages;
  const bool error = severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  std::fprintf(stderr, "[vulkan validation] %s: %s\n", error ? "error" : "warning",
               data->pMessage ? data->pMessage : "(no message)");
  return VK_FALSE;  // never abort the call
}

VkDebugUtilsMessengerCreateInfoEXT messenger_info(std::atomic<uint64_t>* counter) {
  VkDebugUtilsMessengerCreateInfoEXT info{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  info.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                         VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                     VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                     VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  info.pfnUserCallback = on_validation_message;
  info.pUserData = counter;
  return info;
}

bool has_instance_layer(const char* name) {
  uint32_t count = 0;
  vkEnumerateInstanceLayerProperties(&count, nullptr);
  std::vector<VkLayerProperties> layers(count);
  vkEnumerateInstanceLayerProperties(&count, layers.data());
  return std::any_of(layers.begin(), layers.end(), [&](const VkLayerProperties& layer) {
    return std::strcmp(layer.layerName, name) == 0;
  });
}

// The API version the instance asks for: the loader's, capped at 1.3 (hoifit needs 1.1).
uint32_t instance_api_version() {
  uint32_t loader = VK_API_VERSION_1_0;
  vkEnumerateInstanceVersion(&loader);
  if (loader < VK_API_VERSION_1_1)
    throw Error(ErrorKind::NoDevice,
                "the Vulkan loader supports only Vulkan 1.0 and hoifit needs 1.1; update the "
                "Vulkan loader (libvulkan1), or use --backend cpu");
  return std::min(loader, VK_API_VERSION_1_3);
}

// A headless instance (no surface extensions). With validation > 0 the Khronos layer and a
// debug messenger counting into `counter` are enabled; validation == 2 adds
// synchronisation validation.
VkInstance create_instance(int validation, std::atomic<uint64_t>* counter) {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "hoifit";
  app.pEngineName = "hoifit";
  app.apiVersion = instance_api_version();

  std::vector<const char*> layers;
  std::vector<const char*> extensions;
  VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  info.pApplicationInfo = &app;
  // Chained into the create info, the messenger also reports on vkCreateInstance and
  // vkDestroyInstance; the context creates a persistent one for everything in between.
  VkDebugUtilsMessengerCreateInfoEXT messenger = messenger_info(counter);
  const VkValidationFeatureEnableEXT sync =
      VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT;
  VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
  if (validation > 0) {
    if (!has_instance_layer(kValidationLayer))
      throw Error(ErrorKind::NoDevice,
                  "Vulkan validation was requested (HOIFIT_VALIDATION) but the layer " +
                      std::string(kValidationLayer) +
                      " is not installed; install vulkan-validationlayers");
    layers.push_back(kValidationLayer);
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    info.pNext = &messenger;
    if (validation == 2) {
      extensions.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);  // from the layer
      features.enabledValidationFeatureCount = 1;
      features.pEnabledValidationFeatures = &sync;
      features.pNext = &messenger;
      info.pNext = &features;
    }
  }
  info.enabledLayerCount = static_cast<uint32_t>(layers.size());
  info.ppEnabledLayerNames = layers.data();
  info.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  info.ppEnabledExtensionNames = extensions.data();

  VkInstance instance = VK_NULL_HANDLE;
  const VkResult result = vkCreateInstance(&info, nullptr, &instance);
  if (result == VK_ERROR_INCOMPATIBLE_DRIVER || result == VK_ERROR_INITIALIZATION_FAILED)
    throw Error(ErrorKind::NoDevice, "no Vulkan driver found (vkCreateInstance: " +
                                         result_string(result) + "); " + kNoDriverHint);
  check(result, "vkCreateInstance", "the Vulkan loader");
  return instance;
}

// list_devices' short-lived instance.
struct ScopedInstance {
  VkInstance handle;
  ~ScopedInstance() { vkDestroyInstance(handle, nullptr); }
};

// ---------------------------------------------------------------------------------------
// Physical devices
// ---------------------------------------------------------------------------------------

// A physical device with what the context needs beyond DeviceInfo.
struct Candidate {
  VkPhysicalDevice handle = VK_NULL_HANDLE;
  DeviceInfo info;
  uint32_t api_version = 0;
  uint32_t queue_family = 0;  // meaningful when info.has_compute_queue
  uint32_t timestamp_bits = 0;
  VkPhysicalDeviceType type = VK_PHYSICAL_DEVICE_TYPE_OTHER;
  VkPhysicalDeviceLimits limits{};

  // The shaders are SPIR-V 1.3 (Vulkan 1.1) compute shaders.
  bool usable() const { return info.has_compute_queue && api_version >= VK_API_VERSION_1_1; }
};

bool has_device_extension(VkPhysicalDevice device, const char* name) {
  uint32_t count = 0;
  vkEnumerateDeviceExtensionProperties(device, nullptr, &count, nullptr);
  std::vector<VkExtensionProperties> extensions(count);
  vkEnumerateDeviceExtensionProperties(device, nullptr, &count, extensions.data());
  return std::any_of(extensions.begin(), extensions.end(), [&](const VkExtensionProperties& e) {
    return std::strcmp(e.extensionName, name) == 0;
  });
}

const char* type_name(VkPhysicalDeviceType type) {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU:
      return "discrete";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU:
      return "integrated";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU:
      return "virtual";
    case VK_PHYSICAL_DEVICE_TYPE_CPU:
      return "cpu";
    default:
      return "other";
  }
}

// Lower is preferred: discrete > integrated > virtual > CPU > other.
int type_rank(VkPhysicalDeviceType type) {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU:
      return 0;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU:
      return 1;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU:
      return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU:
      return 3;
    default:
      return 4;
  }
}

std::string version_string(uint32_t version) {
  return std::to_string(VK_API_VERSION_MAJOR(version)) + "." +
         std::to_string(VK_API_VERSION_MINOR(version)) + "." +
         std::to_string(VK_API_VERSION_PATCH(version));
}

Candidate describe(VkPhysicalDevice handle, uint32_t index, uint32_t instance_api) {
  Candidate c;
  c.handle = handle;
  VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  VkPhysicalDeviceSubgroupProperties subgroup{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceMaintenance3Properties maintenance3{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES};
  VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
  // The 1.0 query first: the extended one needs a Vulkan 1.1 device.
  vkGetPhysicalDeviceProperties(handle, &props.properties);
  c.api_version = props.properties.apiVersion;
  const bool has_driver_properties =
      std::min(instance_api, c.api_version) >= VK_API_VERSION_1_2 ||
      has_device_extension(handle, VK_KHR_DRIVER_PROPERTIES_EXTENSION_NAME);
  if (c.api_version >= VK_API_VERSION_1_1) {
    props.pNext = &subgroup;
    subgroup.pNext = &maintenance3;
    if (has_driver_properties) maintenance3.pNext = &driver;
    vkGetPhysicalDeviceProperties2(handle, &props);
  }
  const VkPhysicalDeviceProperties& p = props.properties;
  const VkPhysicalDeviceLimits& limits = p.limits;
  c.type = p.deviceType;
  c.limits = limits;

  DeviceInfo& info = c.info;
  info.index = index;
  info.name = p.deviceName;
  info.type = type_name(p.deviceType);
  info.driver = has_driver_properties ? std::string(driver.driverName) + " " + driver.driverInfo
                                      : "driver version " + std::to_string(p.driverVersion);
  info.api_version = version_string(p.apiVersion);
  info.max_storage_buffer_range = limits.maxStorageBufferRange;
  info.max_memory_allocation_size = maintenance3.maxMemoryAllocationSize;
  info.max_shared_memory = limits.maxComputeSharedMemorySize;
  info.max_workgroup_invocations = limits.maxComputeWorkGroupInvocations;
  std::copy_n(limits.maxComputeWorkGroupCount, 3, info.max_workgroup_count.begin());
  std::copy_n(limits.maxComputeWorkGroupSize, 3, info.max_workgroup_size.begin());
  info.max_push_constants = limits.maxPushConstantsSize;
  info.subgroup_size = subgroup.subgroupSize;
  info.subgroup_compute_arithmetic =
      (subgroup.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT) &&
      (subgroup.supportedOperations & VK_SUBGROUP_FEATURE_ARITHMETIC_BIT) &&
      (subgroup.supportedOperations & VK_SUBGROUP_FEATURE_BASIC_BIT);
  info.max_bound_descriptor_sets = limits.maxBoundDescriptorSets;
  info.max_storage_buffers_per_stage = limits.maxPerStageDescriptorStorageBuffers;

  VkPhysicalDeviceMemoryProperties memory;
  vkGetPhysicalDeviceMemoryProperties(handle, &memory);
  for (uint32_t i = 0; i < memory.memoryHeapCount; ++i)
    if (memory.memoryHeaps[i].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
      info.device_local_bytes += memory.memoryHeaps[i].size;

  // The first compute-capable queue family, preferring one with timestamps.
  uint32_t count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(handle, &count, nullptr);
  std::vector<VkQueueFamilyProperties> families(count);
  vkGetPhysicalDeviceQueueFamilyProperties(handle, &count, families.data());
  for (uint32_t i = 0; i < count; ++i) {
    if (!(families[i].queueFlags & VK_QUEUE_COMPUTE_BIT)) continue;
    const bool better =
        !info.has_compute_queue || (c.timestamp_bits == 0 && families[i].timestampValidBits > 0);
    if (better) {
      info.has_compute_queue = true;
      c.queue_family = i;
      c.timestamp_bits = families[i].timestampValidBits;
    }
  }
  info.timestamp_period_ns = c.timestamp_bits > 0 ? limits.timestampPeriod : 0.0;
  return c;
}

std::vector<Candidate> enumerate_devices(VkInstance instance) {
  uint32_t count = 0;
  const VkResult result = vkEnumeratePhysicalDevices(instance, &count, nullptr);
  if (result != VK_ERROR_INITIALIZATION_FAILED)  // what some loaders say when no driver loads
    check(result, "vkEnumeratePhysicalDevices", "the Vulkan loader");
  std::vector<VkPhysicalDevice> handles(count);
  if (count > 0)
    check(vkEnumeratePhysicalDevices(instance, &count, handles.data()),
          "vkEnumeratePhysicalDevices", "the Vulkan loader");
  if (count == 0)
    throw Error(ErrorKind::NoDevice,
                std::string("no Vulkan driver found (no devices); ") + kNoDriverHint);
  const uint32_t instance_api = instance_api_version();
  std::vector<Candidate> devices;
  for (uint32_t i = 0; i < count; ++i) devices.push_back(describe(handles[i], i, instance_api));
  return devices;
}

// Picks the device (see list_devices), marks it chosen and returns its position.
size_t choose_device(std::vector<Candidate>& devices, int requested) {
  std::string source = "requested";
  if (requested == -1) {
    if (const char* value = environment("HOIFIT_DEVICE")) {
      const char* end = value + std::strlen(value);
      const auto [last, error] = std::from_chars(value, end, requested);
      if (error != std::errc() || last != end || requested < 0)
        throw bad_input("HOIFIT_DEVICE must be a device index (see hoifit devices), got '" +
                        std::string(value) + "'");
      source = std::string("HOIFIT_DEVICE=") + value;
    }
  }
  if (requested < -1)
    throw bad_input("a Vulkan device index must be >= 0, got " + std::to_string(requested));

  size_t chosen = devices.size();
  if (requested >= 0) {
    chosen = static_cast<size_t>(requested);
    if (chosen >= devices.size())
      throw bad_input("Vulkan device " + std::to_string(chosen) + " (" + source +
                      ") does not exist: there are " + std::to_string(devices.size()) +
                      " device(s), numbered from 0 (see hoifit devices)");
    const Candidate& device = devices[chosen];
    if (!device.usable())
      throw Error(ErrorKind::NoDevice,
                  "Vulkan device " + std::to_string(chosen) + " (" + device.info.name + ", " +
                      source + ") cannot run hoifit: " +
                      (device.info.has_compute_queue ? "it supports only Vulkan 1.0"
                                                     : "it has no compute queue"));
  } else {
    for (size_t i = 0; i < devices.size(); ++i)
      if (devices[i].usable() && (chosen == devices.size() ||
                                  type_rank(devices[i].type) < type_rank(devices[chosen].type)))
        chosen = i;
    if (chosen == devices.size())
      throw Error(
          ErrorKind::NoDevice,
          std::string("no Vulkan device with a compute queue and Vulkan 1.1; ") + kNoDriverHint);
  }
  devices[chosen].info.chosen = true;
  return chosen;
}

// ---------------------------------------------------------------------------------------
// Memory and pipelines
// ---------------------------------------------------------------------------------------

// The memory types of `allowed` (a memoryTypeBits mask) that suit `memory`, best first.
std::vector<uint32_t> memory_types(const VkPhysicalDeviceMemoryProperties& properties,
                                   uint32_t allowed, Memory memory) {
  VkMemoryPropertyFlags required = 0, preferred = 0, avoided = 0;
  switch (memory) {
    case Memory::Device:
      // Keep host-visible device memory (often a 256 MiB window) for uploads.
      required = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
      avoided = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT;
      break;
    case Memory::Upload:
      required = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
      preferred = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
      break;
    case Memory::Readback:
      required = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
      preferred = VK_MEMORY_PROPERTY_HOST_CACHED_BIT;
      break;
  }
  std::vector<uint32_t> types;
  for (uint32_t i = 0; i < properties.memoryTypeCount; ++i)
    if ((allowed & (1u << i)) && (properties.memoryTypes[i].propertyFlags & required) == required)
      types.push_back(i);
  const auto score = [&](uint32_t type) {
    const VkMemoryPropertyFlags flags = properties.memoryTypes[type].propertyFlags;
    return ((flags & preferred) == preferred ? 2 : 0) + ((flags & avoided) == 0 ? 1 : 0);
  };
  std::stable_sort(types.begin(), types.end(),
                   [&](uint32_t a, uint32_t b) { return score(a) > score(b); });
  return types;
}

// The workgroup size a compute shader declares: the operands of its
// OpExecutionMode %main LocalSize x y z instruction.
std::array<uint32_t, 3> local_size_of(const EmbeddedShader& shader) {
  constexpr uint32_t kMagic = 0x07230203, kOpExecutionMode = 16, kLocalSize = 17;
  constexpr size_t kHeaderWords = 5;
  const uint32_t* words = shader.words;
  const size_t count = shader.word_count;
  if (count < kHeaderWords || words[0] != kMagic)
    throw internal_error(std::string("embedded shader '") + shader.name + "' is not SPIR-V");
  for (size_t i = kHeaderWords; i < count;) {
    const uint32_t length = words[i] >> 16, opcode = words[i] & 0xffff;
    if (length == 0 || i + length > count)
      throw internal_error(std::string("embedded shader '") + shader.name +
                           "': malformed SPIR-V at word " + std::to_string(i));
    if (opcode == kOpExecutionMode && length == 6 && words[i + 2] == kLocalSize)
      return {words[i + 3], words[i + 4], words[i + 5]};
    i += length;
  }
  throw internal_error(std::string("shader '") + shader.name +
                       "' declares no workgroup size (layout(local_size_x = ...) in;)");
}

void destroy_pipeline(VkDevice device, const Pipeline& pipeline) {
  vkDestroyPipeline(device, pipeline.pipeline, nullptr);
  vkDestroyPipelineLayout(device, pipeline.layout, nullptr);
  vkDestroyDescriptorSetLayout(device, pipeline.set_layout, nullptr);
}

// Creates the Vulkan objects of `p` (name, bindings and push_bytes set); on failure the
// caller destroys what was created.
void build_pipeline(VkDevice device, const std::string& device_name, const EmbeddedShader& shader,
                    Pipeline& p) {
  const std::string which = " (pipeline '" + p.name + "')";
  std::vector<VkDescriptorSetLayoutBinding> bindings(p.bindings);
  for (uint32_t i = 0; i < p.bindings; ++i) {
    bindings[i].binding = i;
    bindings[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    bindings[i].descriptorCount = 1;
    bindings[i].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
  }
  VkDescriptorSetLayoutCreateInfo set_info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  set_info.bindingCount = p.bindings;
  set_info.pBindings = bindings.data();
  check(vkCreateDescriptorSetLayout(device, &set_info, nullptr, &p.set_layout),
        "vkCreateDescriptorSetLayout" + which, device_name);

  const VkPushConstantRange push{VK_SHADER_STAGE_COMPUTE_BIT, 0, p.push_bytes};
  VkPipelineLayoutCreateInfo layout_info{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  layout_info.setLayoutCount = 1;
  layout_info.pSetLayouts = &p.set_layout;
  layout_info.pushConstantRangeCount = p.push_bytes > 0 ? 1 : 0;
  layout_info.pPushConstantRanges = &push;
  check(vkCreatePipelineLayout(device, &layout_info, nullptr, &p.layout),
        "vkCreatePipelineLayout" + which, device_name);

  VkShaderModuleCreateInfo module_info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  module_info.codeSize = shader.word_count * sizeof(uint32_t);
  module_info.pCode = shader.words;
  VkShaderModule module = VK_NULL_HANDLE;
  check(vkCreateShaderModule(device, &module_info, nullptr, &module),
        "vkCreateShaderModule" + which, device_name);
  VkComputePipelineCreateInfo info{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  info.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
  info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  info.stage.module = module;
  info.stage.pName = "main";
  info.layout = p.layout;
  const VkResult result =
      vkCreateComputePipelines(device, VK_NULL_HANDLE, 1, &info, nullptr, &p.pipeline);
  vkDestroyShaderModule(device, module, nullptr);
  check(result, "vkCreateComputePipelines" + which, device_name);
}

// Makes the writes of the commands so far (of `stage`, with `access`) visible to later
// dispatches, transfers and host reads; also orders later writes after earlier reads.
void record_barrier(VkCommandBuffer commands, VkPipelineStageFlags stage, VkAccessFlags access) {
  VkMemoryBarrier barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  barrier.srcAccessMask = access;
  barrier.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT |
                          VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT |
                          VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(commands, stage,
                       VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT |
                           VK_PIPELINE_STAGE_HOST_BIT,
                       0, 1, &barrier, 0, nullptr, 0, nullptr);
}

// The size of the range [offset, offset + size) of `buffer`, `size` 0 meaning to the end;
// throws (naming `what`) when the range does not lie within the buffer.
uint64_t range_size(const Buffer& buffer, uint64_t offset, uint64_t size, const std::string& what) {
  if (offset > buffer.size() || (size > buffer.size() - offset))
    throw internal_error(what + ": range of " + std::to_string(size) + " bytes at offset " +
                         std::to_string(offset) + " exceeds the buffer of " +
                         std::to_string(buffer.size()) + " bytes");
  return size > 0 ? size : buffer.size() - offset;
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Devices
// ---------------------------------------------------------------------------------------

std::vector<DeviceInfo> list_devices(int requested) {
  const ScopedInstance instance{create_instance(0, nullptr)};
  std::vector<Candidate> devices = enumerate_devices(instance.handle);
  choose_device(devices, requested);
  std::vector<DeviceInfo> infos;
  for (Candidate& device : devices) infos.push_back(std::move(device.info));
  return infos;
}

std::string format_devices(const std::vector<DeviceInfo>& devices) {
  std::vector<std::array<std::string, 7>> rows = {
      {"", "#", "name", "type", "Vulkan", "memory", "driver"}};
  for (const DeviceInfo& d : devices) {
    char memory[32];
    std::snprintf(memory, sizeof memory, "%.1f GiB",
                  static_cast<double>(d.device_local_bytes) / (1ull << 30));
    rows.push_back({d.chosen ? "*" : "", std::to_string(d.index),
                    d.name + (d.has_compute_queue ? "" : " (no compute queue)"), d.type,
                    d.api_version, memory, d.driver});
  }
  std::array<size_t, 7> widths{};
  for (const auto& row : rows)
    for (size_t i = 0; i < row.size(); ++i) widths[i] = std::max(widths[i], row[i].size());
  std::ostringstream out;
  for (const auto& row : rows) {
    std::string line;
    for (size_t i = 0; i < row.size(); ++i)
      line += row[i] + std::string(widths[i] - row[i].size() + 2, ' ');
    out << line.substr(0, line.find_last_not_of(' ') + 1) << '\n';
  }
  out << "* = the device hoifit uses (choose another with --device <#> or HOIFIT_DEVICE=<#>)\n";
  // The limits hoifit sizes its work by.
  out << "\nlimits used:\n";
  for (const DeviceInfo& d : devices) {
    char line[512];
    std::snprintf(line, sizeof line,
                  "  #%u: storage buffer range %llu MiB, max allocation %llu MiB, shared memory "
                  "%u KiB, subgroup %u%s, workgroup %u invocations, groups %u x %u x %u, push "
                  "constants %u B, timestamps %s\n",
                  d.index, static_cast<unsigned long long>(d.max_storage_buffer_range >> 20),
                  static_cast<unsigned long long>(d.max_memory_allocation_size >> 20),
                  d.max_shared_memory / 1024, d.subgroup_size,
                  d.subgroup_compute_arithmetic ? " (arithmetic)" : " (no arithmetic)",
                  d.max_workgroup_invocations, d.max_workgroup_count[0], d.max_workgroup_count[1],
                  d.max_workgroup_count[2], d.max_push_constants,
                  d.timestamp_period_ns > 0 ? "yes" : "no");
    out << line;
  }
  return out.str();
}

uint64_t total_validation_messages() { return g_validation_messages; }

// ---------------------------------------------------------------------------------------
// Context
// ---------------------------------------------------------------------------------------

struct Context::Impl {
  // Messages from this context's messenger (its pUserData).
  std::atomic<uint64_t> validation_messages{0};
  VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
  VkPhysicalDeviceLimits limits{};
  VkPhysicalDeviceMemoryProperties memory{};
  uint32_t timestamp_bits = 0;  // of the queue family; 0: no timestamps
  // A context is shared by recorders that may live on different threads: the pipeline
  // cache and the queue (vkQueueSubmit) are synchronised here.
  std::mutex pipelines_mutex;
  std::map<std::string, Pipeline, std::less<>> pipelines;  // nodes: references stay valid
  std::mutex queue_mutex;
};

std::shared_ptr<Context> Context::create(const ContextOptions& options) {
  // The constructor is private (no make_shared). A throw below destroys the context,
  // and ~Context releases whatever was created so far.
  std::shared_ptr<Context> context(new Context());
  Context& c = *context;
  c.impl_ = std::make_unique<Impl>();
  c.validation_ = validation_level(options.validation);
  c.instance_ = create_instance(c.validation_, &c.impl_->validation_messages);
  if (c.validation_ > 0) {
    const VkDebugUtilsMessengerCreateInfoEXT info = messenger_info(&c.impl_->validation_messages);
    const auto create_messenger = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(c.instance_, "vkCreateDebugUtilsMessengerEXT"));
    check(create_messenger(c.instance_, &info, nullptr, &c.impl_->messenger),
          "vkCreateDebugUtilsMessengerEXT", "the Vulkan loader");
  }

  std::vector<Candidate> devices = enumerate_devices(c.instance_);
  const Candidate& chosen = devices[choose_device(devices, options.device)];
  c.info_ = chosen.info;
  c.physical_ = chosen.handle;
  c.queue_family_ = chosen.queue_family;
  c.impl_->limits = chosen.limits;
  c.impl_->timestamp_bits = chosen.timestamp_bits;
  vkGetPhysicalDeviceMemoryProperties(c.physical_, &c.impl_->memory);

  const float priority = 1.0f;
  VkDeviceQueueCreateInfo queue{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  queue.queueFamilyIndex = c.queue_family_;
  queue.queueCount = 1;
  queue.pQueuePriorities = &priority;
  VkDeviceCreateInfo info{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  info.queueCreateInfoCount = 1;
  info.pQueueCreateInfos = &queue;
  check(vkCreateDevice(c.physical_, &info, nullptr, &c.device_), "vkCreateDevice", c.info_.name);
  vkGetDeviceQueue(c.device_, c.queue_family_, 0, &c.queue_);
  return context;
}

Context::~Context() {
  if (device_) {
    vkDeviceWaitIdle(device_);
    for (const auto& [name, pipeline] : impl_->pipelines) destroy_pipeline(device_, pipeline);
    vkDestroyDevice(device_, nullptr);
  }
  if (impl_ && impl_->messenger) {
    const auto destroy_messenger = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    destroy_messenger(instance_, impl_->messenger, nullptr);
  }
  if (instance_) vkDestroyInstance(instance_, nullptr);
}

uint64_t Context::validation_messages() const { return impl_->validation_messages; }

Buffer Context::create_buffer(uint64_t bytes, Memory memory) {
  Buffer buffer;
  if (bytes == 0) return buffer;
  const std::string what = mib(bytes) + " (" + memory_name(memory) + ") on " + info_.name;
  if (bytes > info_.max_memory_allocation_size)
    throw bad_input("a buffer of " + what + " exceeds the device's largest allocation (" +
                    mib(info_.max_memory_allocation_size) + "); try a smaller batch");

  // From here on `buffer` owns what is created, also when a step throws.
  buffer.device_ = device_;
  buffer.size_ = bytes;
  VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  info.size = bytes;
  info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
               VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  check(vkCreateBuffer(device_, &info, nullptr, &buffer.buffer_), "vkCreateBuffer of " + what,
        info_.name);

  VkMemoryRequirements requirements;
  vkGetBufferMemoryRequirements(device_, buffer.buffer_, &requirements);
  const std::vector<uint32_t> types =
      memory_types(impl_->memory, requirements.memoryTypeBits, memory);
  if (types.empty())
    throw internal_error(std::string("no memory type suits ") + memory_name(memory) +
                         " buffers on " + info_.name);
  // Best type first; when its heap is full, the next suitable one.
  VkResult result = VK_ERROR_OUT_OF_DEVICE_MEMORY;
  for (uint32_t type : types) {
    VkMemoryAllocateInfo allocate{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    allocate.allocationSize = requirements.size;
    allocate.memoryTypeIndex = type;
    result = vkAllocateMemory(device_, &allocate, nullptr, &buffer.memory_);
    if (result != VK_ERROR_OUT_OF_DEVICE_MEMORY) break;
  }
  if (result == VK_ERROR_OUT_OF_DEVICE_MEMORY || result == VK_ERROR_OUT_OF_HOST_MEMORY)
    throw Error(ErrorKind::OutOfMemory,
                std::string(result == VK_ERROR_OUT_OF_HOST_MEMORY ? "out of host memory"
                                                                  : "out of device memory") +
                    " allocating " + what + "; try a smaller batch, or --backend cpu");
  check(result, "vkAllocateMemory of " + what, info_.name);
  check(vkBindBufferMemory(device_, buffer.buffer_, buffer.memory_, 0),
        "vkBindBufferMemory of " + what, info_.name);
  if (memory != Memory::Device)
    check(vkMapMemory(device_, buffer.memory_, 0, VK_WHOLE_SIZE, 0, &buffer.mapped_),
          "vkMapMemory of " + what, info_.name);
  return buffer;
}

const Pipeline& Context::pipeline(const std::string& shader, uint32_t bindings,
                                  uint32_t push_bytes) {
  const std::lock_guard lock(impl_->pipelines_mutex);
  const std::string layout = std::to_string(bindings) + " bindings and " +
                             std::to_string(push_bytes) + " push-constant bytes";
  if (const auto cached = impl_->pipelines.find(shader); cached != impl_->pipelines.end()) {
    const Pipeline& p = cached->second;
    if (p.bindings != bindings || p.push_bytes != push_bytes)
      throw internal_error("pipeline '" + shader + "' requested with " + layout +
                           " but created with " + std::to_string(p.bindings) + " bindings and " +
                           std::to_string(p.push_bytes) + " push-constant bytes");
    return p;
  }

  const VkPhysicalDeviceLimits& limits = impl_->limits;
  const std::string prefix = "pipeline '" + shader + "' (" + layout + ") on " + info_.name + ": ";
  if (push_bytes % 4 != 0 || push_bytes > limits.maxPushConstantsSize)
    throw internal_error(prefix + "push constants must be a multiple of 4 bytes and at most " +
                         std::to_string(limits.maxPushConstantsSize));
  const uint32_t max_bindings =
      std::min(limits.maxPerStageDescriptorStorageBuffers, kDescriptorsPerPool);
  if (bindings > max_bindings)
    throw internal_error(prefix + "more than " + std::to_string(max_bindings) + " bindings");
  const EmbeddedShader& spirv = find_shader(shader);
  Pipeline p;
  p.name = shader;
  p.bindings = bindings;
  p.push_bytes = push_bytes;
  p.local_size = local_size_of(spirv);
  const auto [x, y, z] = p.local_size;
  if (uint64_t{x} * y * z > limits.maxComputeWorkGroupInvocations ||
      x > limits.maxComputeWorkGroupSize[0] || y > limits.maxComputeWorkGroupSize[1] ||
      z > limits.maxComputeWorkGroupSize[2])
    throw internal_error(prefix + "workgroup size " + std::to_string(x) + "x" + std::to_string(y) +
                         "x" + std::to_string(z) + " exceeds the device's limits (" +
                         std::to_string(limits.maxComputeWorkGroupInvocations) + " invocations, " +
                         std::to_string(limits.maxComputeWorkGroupSize[0]) + "x" +
                         std::to_string(limits.maxComputeWorkGroupSize[1]) + "x" +
                         std::to_string(limits.maxComputeWorkGroupSize[2]) + ")");
  try {
    build_pipeline(device_, info_.name, spirv, p);
  } catch (...) {
    destroy_pipeline(device_, p);
    throw;
  }
  return impl_->pipelines.emplace(shader, std::move(p)).first->second;
}

// ---------------------------------------------------------------------------------------
// Buffer
// ---------------------------------------------------------------------------------------

Buffer::~Buffer() {
  // Freeing the memory also unmaps it.
  if (buffer_) vkDestroyBuffer(device_, buffer_, nullptr);
  if (memory_) vkFreeMemory(device_, memory_, nullptr);
}

Buffer::Buffer(Buffer&& other) noexcept
    : device_(std::exchange(other.device_, VK_NULL_HANDLE)),
      buffer_(std::exchange(other.buffer_, VK_NULL_HANDLE)),
      memory_(std::exchange(other.memory_, VK_NULL_HANDLE)),
      size_(std::exchange(other.size_, 0)),
      mapped_(std::exchange(other.mapped_, nullptr)) {}

Buffer& Buffer::operator=(Buffer&& other) noexcept {
  Buffer taken(std::move(other));
  std::swap(device_, taken.device_);
  std::swap(buffer_, taken.buffer_);
  std::swap(memory_, taken.memory_);
  std::swap(size_, taken.size_);
  std::swap(mapped_, taken.mapped_);
  return *this;  // `taken` frees what this buffer held before
}

// ---------------------------------------------------------------------------------------
// Recorder
// ---------------------------------------------------------------------------------------

struct Recorder::Impl {
  std::shared_ptr<Context> context;
  VkDevice device = VK_NULL_HANDLE;
  VkCommandPool command_pool = VK_NULL_HANDLE;
  VkCommandBuffer commands = VK_NULL_HANDLE;
  VkFence fence = VK_NULL_HANDLE;
  bool recording = false;  // between begin() and submit_and_wait()
  bool pending = false;    // submitted and not yet seen finished (after a wait timed out)

  // Descriptor pools: the first `pools_used` hold this recording's sets; the last of them
  // has room for `sets_left` sets and `descriptors_left` descriptors.
  std::vector<VkDescriptorPool> descriptor_pools;
  size_t pools_used = 0;
  uint32_t sets_left = 0;
  uint32_t descriptors_left = 0;

  // Timestamp i of this recording is query i % kQueriesPerPool of pool i / kQueriesPerPool.
  std::vector<VkQueryPool> query_pools;
  std::vector<std::string> labels;
  std::vector<std::pair<std::string, double>> timings;

  ~Impl();
  const std::string& device_name() const { return context->info_.name; }
  void require_recording(const std::string& what) const;
  VkDescriptorSet allocate_set(VkDescriptorSetLayout layout, uint32_t bindings);
  void wait();
  void resolve_timestamps();
};

Recorder::Impl::~Impl() {
  if (!device) return;  // the constructor threw before there was anything to release
  if (pending) vkWaitForFences(device, 1, &fence, VK_TRUE, kSubmitTimeoutNs);  // best effort
  for (VkQueryPool pool : query_pools) vkDestroyQueryPool(device, pool, nullptr);
  for (VkDescriptorPool pool : descriptor_pools) vkDestroyDescriptorPool(device, pool, nullptr);
  vkDestroyFence(device, fence, nullptr);
  vkDestroyCommandPool(device, command_pool, nullptr);  // frees `commands`
}

void Recorder::Impl::require_recording(const std::string& what) const {
  if (!recording) throw internal_error(what + ": the recorder is not recording (call begin())");
}

VkDescriptorSet Recorder::Impl::allocate_set(VkDescriptorSetLayout layout, uint32_t bindings) {
  // Counting the pool's room ourselves keeps allocation from ever failing (and the
  // validation layer from reporting an exhausted pool).
  if (pools_used == 0 || sets_left == 0 || descriptors_left < bindings) {
    if (pools_used == descriptor_pools.size()) {
      const VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kDescriptorsPerPool};
      VkDescriptorPoolCreateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
      info.maxSets = kSetsPerPool;
      info.poolSizeCount = 1;
      info.pPoolSizes = &size;
      VkDescriptorPool pool = VK_NULL_HANDLE;
      check(vkCreateDescriptorPool(device, &info, nullptr, &pool), "vkCreateDescriptorPool",
            device_name());
      descriptor_pools.push_back(pool);
    }
    ++pools_used;
    sets_left = kSetsPerPool;
    descriptors_left = kDescriptorsPerPool;
  }
  VkDescriptorSetAllocateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  info.descriptorPool = descriptor_pools[pools_used - 1];
  info.descriptorSetCount = 1;
  info.pSetLayouts = &layout;
  VkDescriptorSet set = VK_NULL_HANDLE;
  check(vkAllocateDescriptorSets(device, &info, &set), "vkAllocateDescriptorSets", device_name());
  --sets_left;
  descriptors_left -= bindings;
  return set;
}

void Recorder::Impl::wait() {
  const VkResult result = vkWaitForFences(device, 1, &fence, VK_TRUE, kSubmitTimeoutNs);
  if (result == VK_TIMEOUT)
    throw Error(ErrorKind::DeviceLost, "GPU timeout: work submitted to " + device_name() +
                                           " did not finish within 10 minutes; try a smaller "
                                           "batch, or --backend cpu");
  pending = false;
  check(result, "vkWaitForFences", device_name());
}

void Recorder::Impl::resolve_timestamps() {
  timings.clear();
  if (labels.empty()) return;
  std::vector<uint64_t> ticks(labels.size());
  for (size_t first = 0; first < ticks.size(); first += kQueriesPerPool) {
    const auto count =
        static_cast<uint32_t>(std::min<size_t>(kQueriesPerPool, ticks.size() - first));
    check(vkGetQueryPoolResults(device, query_pools[first / kQueriesPerPool], 0, count,
                                count * sizeof(uint64_t), ticks.data() + first, sizeof(uint64_t),
                                VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
          "vkGetQueryPoolResults", device_name());
  }
  // Only the low timestampValidBits bits count (differences wrap around there).
  const uint32_t bits = context->impl_->timestamp_bits;
  const uint64_t mask = bits >= 64 ? ~uint64_t{0} : (uint64_t{1} << bits) - 1;
  const double ms_per_tick = context->info_.timestamp_period_ns * 1e-6;
  for (size_t i = 0; i < ticks.size(); ++i)
    timings.emplace_back(labels[i],
                         static_cast<double>((ticks[i] - ticks[0]) & mask) * ms_per_tick);
}

Recorder::Recorder(std::shared_ptr<Context> context) : impl_(std::make_unique<Impl>()) {
  if (!context) throw internal_error("Recorder: no context");
  Impl& r = *impl_;
  r.device = context->device_;
  r.context = std::move(context);
  // From here on ~Impl releases what is created, also when a step throws.
  VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pool_info.flags = VK_COMMAND_POOL_CREATE_TRANSIENT_BIT;
  pool_info.queueFamilyIndex = r.context->queue_family_;
  check(vkCreateCommandPool(r.device, &pool_info, nullptr, &r.command_pool), "vkCreateCommandPool",
        r.device_name());
  VkCommandBufferAllocateInfo buffer_info{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  buffer_info.commandPool = r.command_pool;
  buffer_info.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  buffer_info.commandBufferCount = 1;
  check(vkAllocateCommandBuffers(r.device, &buffer_info, &r.commands), "vkAllocateCommandBuffers",
        r.device_name());
  VkFenceCreateInfo fence_info{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  check(vkCreateFence(r.device, &fence_info, nullptr, &r.fence), "vkCreateFence", r.device_name());
}

Recorder::~Recorder() = default;

void Recorder::begin() {
  Impl& r = *impl_;
  if (r.pending) r.wait();
  // Starting over while recording is allowed: the pool reset discards the open recording.
  check(vkResetCommandPool(r.device, r.command_pool, 0), "vkResetCommandPool", r.device_name());
  for (VkDescriptorPool pool : r.descriptor_pools) vkResetDescriptorPool(r.device, pool, 0);
  r.pools_used = 0;
  r.labels.clear();
  r.timings.clear();
  VkCommandBufferBeginInfo info{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  info.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  check(vkBeginCommandBuffer(r.commands, &info), "vkBeginCommandBuffer", r.device_name());
  r.recording = true;
}

void Recorder::dispatch(const Pipeline& pipeline, const std::vector<BufferRange>& buffers,
                        const void* push, uint32_t push_bytes, uint32_t groups_x, uint32_t groups_y,
                        uint32_t groups_z) {
  Impl& r = *impl_;
  const std::string what = "dispatch of '" + pipeline.name + "'";
  const auto fail = [&](const std::string& problem) {
    return internal_error(what + ": " + problem);
  };
  r.require_recording(what);
  if (!pipeline.pipeline) throw fail("the pipeline was not created by Context::pipeline");
  if (buffers.size() != pipeline.bindings)
    throw fail(std::to_string(buffers.size()) + " buffers given for " +
               std::to_string(pipeline.bindings) + " bindings");
  if (push_bytes != pipeline.push_bytes || (push_bytes > 0 && !push))
    throw fail(std::to_string(push_bytes) + " push-constant bytes given" +
               (push_bytes > 0 && !push ? " without data" : "") + ", the pipeline takes " +
               std::to_string(pipeline.push_bytes));

  const VkPhysicalDeviceLimits& limits = r.context->impl_->limits;
  std::vector<VkDescriptorBufferInfo> infos(buffers.size());
  for (size_t i = 0; i < buffers.size(); ++i) {
    const BufferRange& range = buffers[i];
    const std::string binding = what + ", binding " + std::to_string(i);
    if (!range.buffer || !range.buffer->handle())
      throw internal_error(binding + ": no buffer (null or of size 0)");
    const uint64_t size = range_size(*range.buffer, range.offset, range.size, binding);
    if (size == 0) throw internal_error(binding + ": empty range at the end of the buffer");
    if (range.offset % limits.minStorageBufferOffsetAlignment != 0)
      throw internal_error(binding + ": offset " + std::to_string(range.offset) +
                           " is not a multiple of minStorageBufferOffsetAlignment (" +
                           std::to_string(limits.minStorageBufferOffsetAlignment) + ")");
    if (size > limits.maxStorageBufferRange)
      throw internal_error(binding + ": range of " + std::to_string(size) +
                           " bytes exceeds maxStorageBufferRange (" +
                           std::to_string(limits.maxStorageBufferRange) + ")");
    infos[i] = {range.buffer->handle(), range.offset, size};
  }
  const std::array<uint32_t, 3> groups{groups_x, groups_y, groups_z};
  for (int d = 0; d < 3; ++d)
    if (groups[d] > limits.maxComputeWorkGroupCount[d])
      throw fail(std::to_string(groups[d]) + " workgroups in " + std::string(1, "xyz"[d]) +
                 ", the device allows at most " +
                 std::to_string(limits.maxComputeWorkGroupCount[d]));
  if (groups_x == 0 || groups_y == 0 || groups_z == 0) return;  // no work

  if (pipeline.bindings > 0) {
    const VkDescriptorSet set = r.allocate_set(pipeline.set_layout, pipeline.bindings);
    std::vector<VkWriteDescriptorSet> writes(infos.size());
    for (size_t i = 0; i < infos.size(); ++i) {
      writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
      writes[i].dstSet = set;
      writes[i].dstBinding = static_cast<uint32_t>(i);
      writes[i].descriptorCount = 1;
      writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
      writes[i].pBufferInfo = &infos[i];
    }
    vkUpdateDescriptorSets(r.device, static_cast<uint32_t>(writes.size()), writes.data(), 0,
                           nullptr);
    vkCmdBindDescriptorSets(r.commands, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.layout, 0, 1, &set,
                            0, nullptr);
  }
  vkCmdBindPipeline(r.commands, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.pipeline);
  if (push_bytes > 0)
    vkCmdPushConstants(r.commands, pipeline.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes,
                       push);
  vkCmdDispatch(r.commands, groups_x, groups_y, groups_z);
  record_barrier(r.commands, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT);
}

void Recorder::fill_zero(const Buffer& buffer, uint64_t offset, uint64_t size) {
  Impl& r = *impl_;
  r.require_recording("fill_zero");
  size = range_size(buffer, offset, size, "fill_zero");
  if (offset % 4 != 0 || size % 4 != 0)
    throw internal_error("fill_zero: offset " + std::to_string(offset) + " and size " +
                         std::to_string(size) + " must be multiples of 4");
  if (size == 0) return;
  vkCmdFillBuffer(r.commands, buffer.handle(), offset, size, 0);
  record_barrier(r.commands, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT);
}

void Recorder::copy(const Buffer& src, uint64_t src_offset, const Buffer& dst, uint64_t dst_offset,
                    uint64_t size) {
  Impl& r = *impl_;
  r.require_recording("copy");
  if (size == 0) return;
  range_size(src, src_offset, size, "copy (source)");
  range_size(dst, dst_offset, size, "copy (destination)");
  if (&src == &dst && src_offset < dst_offset + size && dst_offset < src_offset + size)
    throw internal_error("copy: source and destination ranges overlap");
  const VkBufferCopy region{src_offset, dst_offset, size};
  vkCmdCopyBuffer(r.commands, src.handle(), dst.handle(), 1, &region);
  record_barrier(r.commands, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT);
}

void Recorder::timestamp(const std::string& label) {
  Impl& r = *impl_;
  r.require_recording("timestamp");
  if (r.context->impl_->timestamp_bits == 0) return;
  const size_t n = r.labels.size();
  const size_t pool = n / kQueriesPerPool;
  const auto query = static_cast<uint32_t>(n % kQueriesPerPool);
  if (pool == r.query_pools.size()) {
    VkQueryPoolCreateInfo info{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    info.queryType = VK_QUERY_TYPE_TIMESTAMP;
    info.queryCount = kQueriesPerPool;
    VkQueryPool created = VK_NULL_HANDLE;
    check(vkCreateQueryPool(r.device, &info, nullptr, &created), "vkCreateQueryPool",
          r.device_name());
    r.query_pools.push_back(created);
  }
  // Queries must be reset before they are written; a pool's first query of this recording
  // resets the whole pool (query commands execute in submission order).
  if (query == 0) vkCmdResetQueryPool(r.commands, r.query_pools[pool], 0, kQueriesPerPool);
  vkCmdWriteTimestamp(r.commands, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, r.query_pools[pool], query);
  r.labels.push_back(label);
}

void Recorder::submit_and_wait() {
  Impl& r = *impl_;
  r.require_recording("submit_and_wait");
  r.recording = false;
  check(vkEndCommandBuffer(r.commands), "vkEndCommandBuffer", r.device_name());
  check(vkResetFences(r.device, 1, &r.fence), "vkResetFences", r.device_name());
  VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &r.commands;
  {
    const std::lock_guard lock(r.context->impl_->queue_mutex);
    check(vkQueueSubmit(r.context->queue_, 1, &submit, r.fence), "vkQueueSubmit", r.device_name());
  }
  r.pending = true;
  r.wait();
  r.resolve_timestamps();
}

std::vector<std::pair<std::string, double>> Recorder::timings() const { return impl_->timings; }

}  // namespace hoifit::vk
