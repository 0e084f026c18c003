#pragma once
// The LibTorch plugin (libreefsearch-torch.so): the ResNet18 network and the trainable networks
// are the only code that needs LibTorch, and they live in a module opened at run time, so that
// every command and window that needs no neural network starts without LibTorch (and the Qt and
// OpenCV modules Debian's LibTorch drags in). core/embed/resnet18.h and core/train/triplet_net.h
// call it through symbols looked up here; nothing else needs to know.
//
// Where it is looked for, first found wins: $REEF_TORCH_PLUGIN (a path), the installed
// <exe dir>/../lib/reefsearch/, the executable's own folder, then, for a program that runs from the
// build tree it was built in, that tree's plugin.
// A file that is not our plugin, or one from another build (its ABI string differs), is refused
// with a message that names it; nothing is half-loaded.

#include <string>

namespace reef {

// The plugin's ABI string: project version, the commit configured, and compiler. The plugin exports
// the same string as reef_torch_plugin_abi(); a mismatch refuses the file. (Reconfigure to refresh
// the commit; a build tree always builds its programs and its plugin from one configuration.)
const char* torchPluginAbi();

// Loads the plugin once (thread-safe) and returns the address of `symbol`, or nullptr with the reason
// in *why (not found: where it looked; not loadable; not ours; another build).
void* torchPluginSymbol(const char* symbol, std::string* why);

// The plugin file that would be loaded ("" when none is found); does not load it.
std::string findTorchPlugin();

// Whether the plugin has been loaded in this process (LibTorch is then mapped).
bool torchPluginLoaded();

}  // namespace reef
