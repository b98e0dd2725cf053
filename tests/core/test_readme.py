"""The README's plugin example runs as printed, and the kind it names builds it."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def test_the_readme_plugin_example_registers_and_detects():
    from furniseg_toy.fronts import grid_layout, toy_front

    from furniseg.core.registry import EDGES

    text = README.read_text()
    section = text[text.index("## Writing a plugin") :]
    (code,) = re.findall(r"```python\n(.*?)```", section, flags=re.S)[:1]
    namespace: dict = {}
    if "sobel" not in EDGES.names():
        exec(compile(code, "README.md", "exec"), namespace)
    edges = EDGES.build({"name": "sobel", "threshold": 0.3}, where="edges")
    boxes, labels = grid_layout(200, 150, [[0.5, 0.5], [1.0]])
    front = toy_front(boxes, labels, 200, 150)
    out = edges.detect(front)
    assert out.binary.shape == front.gray.shape and out.binary.any()
