# The demo's ResNet-18 baseline (torchvision's, from scratch) at 64 x 48, 2 folds: an epoch costs
# four SNN epochs on a CPU, and two folds train on half as many trials in all as three.
model: resnet18
input_size: [64, 48]
folds: 2
# Folds of whole parts: the cross-validated error, and the interval sized on it, is an error on
# parts the fold's model never saw.
fold_by: part
# A fixed schedule, as the SNN's: the learning rate falls along a cosine, the last epoch is kept
# (docs/training.md, "Why the demo's settings").
epochs: 5
lr_schedule: cosine
selection: last
# What the robot knows without the sensor, as input: the model predicts a correction over a
# line in F_G fitted on each fold's training trials (docs/training.md); it needs F_G to predict.
grip_force: true
prior: fg_line
# AdamW at 3e-4 without SAM: the ResNet-18 sat on the line at 1e-3 and above, and SAM's second
# pass buys less than the epochs its time buys (docs/training.md, "Why the demo's settings").
optimizer: adamw
lr: 0.0003
sam: false
# Each frame normalised by its own statistics, not the training images': the model then carries to
# a sensor unit it never saw (another illumination, offset and noise) within 1.01x of its own
# unit's error, where normalised by the dataset it lost up to 2.1x (docs/sensors.md, "Sensor units").
frame_norm: per_frame
