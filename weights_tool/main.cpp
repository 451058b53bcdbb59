// weights_tool: PyTorch checkpoints (.pkl/.pth/.pt) -> safetensors; list; verify.
#include <CLI/CLI.hpp>
#include <iostream>

#include "dytanvo/manifests/manifests.h"
#include "runtime/weights/dtype.h"
#include "weights_tool/commands.h"

namespace tool = dytanvo::weights_tool;

int main(int argc, char** argv) {
  CLI::App app{"Convert, list and verify DytanVO weight files (PyTorch checkpoints and safetensors)"};
  app.require_subcommand(1);

  std::string in, out;
  tool::ConvertOptions convert_options;
  auto* convert = app.add_subcommand("convert", "Convert a PyTorch checkpoint to safetensors");
  convert->add_option("input", in, "checkpoint (.pkl/.pth/.pt)")->required();
  convert->add_option("output", out, "safetensors file to write")->required();
  convert->add_flag("--keep-dtype", convert_options.keep_dtype, "keep F16/BF16/F64 tensors instead of converting to F32");
  convert->add_flag("--force", convert_options.force, "replace the output file if it exists");

  std::string list_file;
  auto* list = app.add_subcommand("list", "One line per tensor: name dtype shape elements");
  list->add_option("file", list_file, "checkpoint or safetensors file")->required();

  std::string verify_file;
  tool::VerifyOptions verify_options;
  auto* verify = app.add_subcommand("verify", "Check a file against the tensor manifest of a network");
  verify->add_option("file", verify_file, "checkpoint or safetensors file")->required();
  verify->add_option("--model", verify_options.model, "network")
      ->required()
      ->check(CLI::IsMember(dytanvo::manifests::model_names()));
  verify->add_flag("--strict", verify_options.strict, "fail on tensors the network does not use");
  verify->add_flag("--all", verify_options.show_all, "list every unexpected tensor");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  try {
    if (*convert) return tool::convert(in, out, convert_options, std::cout);
    if (*list) return tool::list(list_file, std::cout);
    if (*verify) return tool::verify(verify_file, verify_options, std::cout);
  } catch (const dytanvo::weights::WeightError& e) {
    std::cerr << "weights_tool: " << e.what() << '\n';
    return tool::kBadInput;
  } catch (const std::exception& e) {
    std::cerr << "weights_tool: unexpected error: " << e.what() << '\n';
    return tool::kBadInput;
  }
  return tool::kBadInput;
}
