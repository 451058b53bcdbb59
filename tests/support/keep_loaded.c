/* Preloaded into the sanitizer runs of the Vulkan suites (scripts/sanitize.sh): dlclose() does
   nothing, so the Vulkan driver and layers stay mapped after vkDestroyInstance. Unloaded, their
   globals vanish with the pointers they held, and LeakSanitizer would report the blocks those
   pointed to as leaks it cannot even name (<unknown module>). Nothing else changes. */
int dlclose(void* handle) {
  (void)handle;
  return 0;
}
