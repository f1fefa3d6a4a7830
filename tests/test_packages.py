"""The three top-level packages resolve to this repository, not to a builtin or a same-named PyPI package."""

from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_packages_resolve_to_this_repository():
    import vad
    from eval import config as eval_config
    from safety import config as safety_config

    for module in (vad, eval_config, safety_config):
        assert REPO in Path(module.__file__).resolve().parents, module.__file__


def test_safety_never_imports_torch_or_vad():
    for path in (REPO / "safety").rglob("*.py"):
        text = path.read_text()
        for line in text.splitlines():
            stripped = line.strip()
            assert not stripped.startswith(("import torch", "from torch", "import vad", "from vad")), (
                f"{path}: {stripped}"
            )
