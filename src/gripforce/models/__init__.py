"""Models built by name: the Stability Neural Network and the ResNet-18 baseline."""

from gripforce.models import resnet18 as _resnet18  # noqa: F401  (registers "resnet18")
from gripforce.models import snn as _snn  # noqa: F401  (registers "snn", "snn_narrow")
from gripforce.models.registry import (
    create_model,
    list_models,
    model_arguments,
    register_model,
    registered_name,
)

__all__ = ["create_model", "list_models", "model_arguments", "register_model", "registered_name"]
