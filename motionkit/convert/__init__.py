"""Dataset converters: raw motion datasets -> HumanML3D-layout folders (see docs/converters.md).

- :mod:`.dataset`: the interface a dataset module provides (``DATASET`` with
  ``scan(root, options) -> DatasetScan`` and a ``loader(clip, raw) -> Motion``);
- :mod:`.aistpp`, :mod:`.beat2`, :mod:`.humanml3d`: the AIST++, BEAT2 and HumanML3D (AMASS) dataset modules;
  :data:`DATASETS` lists them by name;
- :func:`run_conversion`: the runner (process pool, resume, staging, lists,
  statistics, manifest); :func:`aist_conversion` / :func:`beat_conversion`
  scan one dataset;
- :mod:`.slicing`: the training slices ``{id}_slice{k}`` every model repository's loader keeps.
"""

from ..audio.features import AUDIO_FEATURE_DIM, AUDIO_RECIPE, audio_features
from ..synthetic import make_aist_corpus, synthesize_dance
from . import aistpp, beat2, humanml3d
from .aistpp import aist_conversion, music_bpm, parse_sequence_name
from .beat2 import beat_conversion
from .dataset import (AudioTrack, Clip, Conversion, Dataset, DatasetScan, EmptySplitError, InputError, Motion,
                      OutputFolderError)
from .runner import ConversionResult, run_conversion
from .slicing import SLICE_PRESETS, SliceSpec, slice_spec

#: Every dataset module's declaration, by source name.
DATASETS = {dataset.name: dataset for dataset in (aistpp.DATASET, beat2.DATASET, humanml3d.DATASET)}

__all__ = [
    "DATASETS",
    "Dataset",
    "DatasetScan",
    "Clip",
    "AudioTrack",
    "Motion",
    "aist_conversion",
    "beat_conversion",
    "run_conversion",
    "Conversion",
    "ConversionResult",
    "InputError",
    "OutputFolderError",
    "EmptySplitError",
    "SliceSpec",
    "SLICE_PRESETS",
    "slice_spec",
    "audio_features",
    "AUDIO_FEATURE_DIM",
    "AUDIO_RECIPE",
    "make_aist_corpus",
    "synthesize_dance",
    "music_bpm",
    "parse_sequence_name",
]
