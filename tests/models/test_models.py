import pytest
import torch

from gripforce.errors import ConfigError
from gripforce.models import create_model, list_models


@pytest.mark.parametrize("name", list_models())
@pytest.mark.parametrize("theta", [False, True])
def test_every_model_runs_forward_and_backward(name, theta):
    torch.manual_seed(0)
    model = create_model(name, input_size=(64, 48), theta=theta)
    pair = torch.randn(4, 2, 3, 48, 64)
    angle = torch.tensor([-45.0, 0.0, 15.0, 90.0])
    out = model(pair, angle if theta else None)
    assert out.shape == (4,)
    assert torch.isfinite(out).all() and (out >= 0).all() and (out <= 1).all()
    out.sum().backward()
    grads = [p.grad for p in model.parameters() if p.requires_grad]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    n = sum(p.numel() for p in model.parameters())
    print(f"{name} (theta={theta}): {n:,} parameters")
    assert n > (500_000 if name == "snn_narrow" else 1_000_000)  # the paper's widths: millions of weights


def test_theta_models_demand_theta():
    model = create_model("snn", input_size=(64, 48), theta=True)
    with pytest.raises(ValueError, match="takes theta"):
        model(torch.randn(2, 2, 3, 48, 64))


def test_snn_flatten_follows_the_input_size():
    small = create_model("snn", input_size=(64, 48))
    native = create_model("snn", input_size=(640, 480))
    assert small.interpreter.mlp[0].in_features == 32  # 32 filters x 1 x 1
    assert native.interpreter.mlp[0].in_features == 32 * 8 * 10  # 60x80 after the encoder, pooled 3 times
    assert native(torch.randn(2, 2, 3, 480, 640)).shape == (2,)


@pytest.mark.parametrize(
    "name, encoder", [("snn", "encoder"), ("snn_narrow", "encoder"), ("resnet18", "trunk")]
)
def test_the_two_jaws_share_one_encoder(name, encoder):
    """Both jaws' images go through one encoder in one pass: its tensors are the model's only
    copy of them, and a perturbation of one of its weights moves both jaws' features."""
    model = create_model(name, input_size=(64, 48)).eval()
    enc = getattr(model, encoder)
    outside = {id(p) for n, p in model.named_parameters() if not n.startswith(f"{encoder}.")}
    assert not outside & {id(p) for p in enc.parameters()}  # no second copy elsewhere in the model
    seen: list[torch.Tensor] = []
    enc.register_forward_hook(lambda module, inputs, output: seen.append(output.detach().clone()))
    pair = torch.randn(3, 2, 3, 48, 64)
    with torch.no_grad():
        model(pair)
        (before,) = seen  # one pass over the six images
        first = next(enc.parameters())
        first.add_(0.5 * torch.randn_like(first))
        model(pair)
    after = seen[1]
    moved = (after - before).reshape(3, 2, -1).abs().amax(dim=(0, 2))  # per jaw: left, right
    assert before.shape[0] == 6 and (moved > 1e-4).all(), moved


def test_unknown_model_and_bad_arguments():
    with pytest.raises(ConfigError, match="model 'vgg': not a registered model"):
        create_model("vgg")
    with pytest.raises(
        ConfigError,
        match=r"model 'snn': widths: Extra inputs are not permitted \(its arguments: input_size, ",
    ):
        create_model("snn", widths=3)
    with pytest.raises(ConfigError, match=r"model 'snn': encoder.1: Input should be a valid integer"):
        create_model("snn", encoder=[32, "wide"])
    with pytest.raises(
        ConfigError, match=r"model 'resnet18': prior: Input should be 'none', 'fg_line' or 'configuration'"
    ):
        create_model("resnet18", prior="line")
    with pytest.raises(ConfigError, match=r"model 'snn': model_args \{'stem': -4\}"):
        create_model("snn", stem=-4)


def test_snn_narrow_is_the_snn_at_the_demo_widths():
    """A variant registered by name builds the same network as its architecture with the
    variant's arguments: same layers, same parameter count, same initial weights under one seed."""
    import torch

    args = {"input_size": (64, 48), "grip_force": True, "prior": "fg_line"}
    torch.manual_seed(0)
    narrow = create_model("snn_narrow", **args)
    torch.manual_seed(0)
    spelled = create_model("snn", **args, stem=16, encoder=[32, 64, 128], decoder=[64, 32, 16, 16])
    a, b = narrow.state_dict(), spelled.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    with pytest.raises(ConfigError, match="model 'snn_narrow': stem: Extra inputs are not permitted"):
        create_model("snn_narrow", stem=8)


def test_configs_take_their_model_names_from_the_registry():
    """The registry is the only list of model names: a config naming another is refused with the list."""
    from gripforce.config import parse_config
    from gripforce.models import list_models
    from gripforce.training.config import TrainConfig
    from gripforce.training.space import SearchSpace

    assert set(list_models()) >= {"snn", "resnet18"}
    with pytest.raises(
        ConfigError,
        match=r"x.yaml: model = 'vgg': not a registered model \(have: resnet18, snn, snn_narrow\)",
    ):
        parse_config(TrainConfig, {"model": "vgg"}, source="x.yaml")
    with pytest.raises(ConfigError, match="not a registered model"):
        parse_config(
            SearchSpace,
            {"model": "vgg", "params": {"lr": {"type": "float", "low": 0.01, "high": 0.1}}},
            source="s.yaml",
        )
    assert parse_config(TrainConfig, {"model": "resnet18"}).model == "resnet18"
