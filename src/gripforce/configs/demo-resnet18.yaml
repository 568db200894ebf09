# The demo's ResNet-18 baseline (torchvision's, from scratch) at 64 x 48, 3 folds.
model: resnet18
input_size: [64, 48]
folds: 3
epochs: 6
