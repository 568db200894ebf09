"""Deployment: the predictor (PyTorch or ONNX Runtime), the decision rule, the HTTP service."""
