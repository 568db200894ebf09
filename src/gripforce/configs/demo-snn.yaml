# The demo's SNN: the paper's architecture with narrower convolutions (16..128 filters instead
# of 64..512) and the paper's dense head, at 64 x 48, 3 folds: minutes on a 2-core CPU.
model: snn
model_args: {stem: 16, encoder: [32, 64, 128], decoder: [64, 32, 16, 16]}
input_size: [64, 48]
folds: 3
epochs: 8
