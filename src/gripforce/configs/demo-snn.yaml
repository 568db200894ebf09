# The demo's SNN: the paper's architecture with narrower convolutions (16..128 filters instead
# of 64..512; the registered variant snn_narrow) and the paper's dense head, at 64 x 48, 2 folds:
# minutes on a 2-core CPU (two folds train on half as many trials in all as three).
model: snn_narrow
input_size: [64, 48]
folds: 2
# Folds of whole parts: the cross-validated error, and the interval sized on it, is an error on
# parts the fold's model never saw.
fold_by: part
# A fixed schedule: 12 epochs, the learning rate falling along a cosine, the last epoch kept;
# every training trial of a fold is fitted on (no inner split) and the last epochs settle
# (docs/training.md, "Why the demo's settings").
epochs: 12
lr_schedule: cosine
selection: last
# What the robot knows without the sensor, as input: the model predicts a correction over a
# line in F_G fitted on each fold's training trials (docs/training.md); it needs F_G to predict.
grip_force: true
prior: fg_line
# AdamW: that correction's residuals are a few hundredths of a label unit, too small for SGD's
# steps to move the model off the line in a few epochs (docs/training.md, "Optimiser").
optimizer: adamw
lr: 0.001
# Each frame normalised by its own statistics, not the training images': the model then carries to
# a sensor unit it never saw (another illumination, offset and noise) within 1.01x of its own
# unit's error, where normalised by the dataset it lost up to 2.1x (docs/sensors.md, "Sensor units").
frame_norm: per_frame
