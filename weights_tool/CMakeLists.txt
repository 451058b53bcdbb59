# weights_tool: convert / list / verify PyTorch checkpoints and safetensors files.
