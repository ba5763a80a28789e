"""Learning Using Privileged Information as importance weighting (thesis §5.3.1, fig. 5.4; a negative result
there, re-examinable here with ``lad train --lupi COLUMN``).

The target is an imperfect assistant's angular stick (e.g. a remote person who must infer the driver's goal).
The privileged signal — the optimal, goal-aware command a path planner gives — is known only while
training. Samples where the two agree are the ones the assistant could read the driver's intention in: they
weigh more, and the demand on hard or impossible samples is relaxed::

    w_lupi = w_dataset * exp(-((target - privileged) / scale)^2)

The privileged signal is a dataset column (one value per frame, the last of its width is the angular stick).
Every simulated lap records the optimal command beside the assistant's: the driver's intended stick, on the
bag's ``/joy_intended`` topic, becomes the dataset's ``privileged.intended`` column (the default of
``lad train --lupi``). A lab's own recordings can bring theirs through the topic map (``intended:``) or
:func:`attach_column`; a missing column is a clear error.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from lad.core.errors import DatasetError
from lad.data.dataset import DATA_FILE, LadDataset
from lad.learn.inputs import TrainingData


def lupi_weights(target: np.ndarray, privileged: np.ndarray, weight: np.ndarray, scale: float) -> np.ndarray:
    """``weight * exp(-((target - privileged) / scale)^2)``, float32 ``(F,)``."""
    return (weight * np.exp(-(((target - privileged) / scale) ** 2))).astype(np.float32)


def lupi_weights_for(data: TrainingData, column: str, scale: float) -> np.ndarray:
    """LUPI weights of every frame of ``data`` from the privileged ``column`` of its dataset."""
    ds = LadDataset(data.root)
    names = pq.read_schema(data.root / DATA_FILE).names
    if column not in names:
        raise DatasetError(data.root, f"has no column {column!r} with the privileged (optimal) signal LUPI needs",
                           f"add it (lad.learn.lupi.attach_column) or choose one of: "
                           f"{', '.join(c for c in names if c.startswith(('observation', 'action', 'privileged')))}")
    privileged = ds.column(column).astype(np.float32).reshape(len(data.splits["train"].target), -1)[:, -1]
    if not np.isfinite(privileged).all():
        raise DatasetError(data.root, f"column {column!r} has NaN or infinite values", "fix the privileged signal")
    train = data.splits["train"]
    return lupi_weights(train.target, privileged, train.weight, scale)


def attach_column(root: str | Path, name: str, values: np.ndarray) -> None:
    """Add (or replace) a per-frame float32 column ``name`` of ``values (F,)`` to a dataset, declared in
    ``meta/info.json`` as a feature of shape (1,)."""
    root = Path(root)
    table = pq.read_table(root / DATA_FILE)
    values = np.asarray(values, dtype=np.float32).reshape(-1)
    if len(values) != table.num_rows:
        raise DatasetError(root, f"has {table.num_rows} frames, not {len(values)}", "give one value per frame")
    column = pa.FixedSizeListArray.from_arrays(pa.array(values), 1)
    if name in table.column_names:
        table = table.set_column(table.column_names.index(name), name, column)
    else:
        table = table.append_column(name, column)
    pq.write_table(table, root / DATA_FILE)
    info_path = root / "meta/info.json"
    info = json.loads(info_path.read_text(encoding="utf-8"))
    info["features"][name] = {"dtype": "float32", "shape": [1], "names": ["angular"]}
    info_path.write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
