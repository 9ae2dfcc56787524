"""Names of a HumanML3D-layout folder, defined once for the writer (converters) and the reader (``motionkit.data``).

Layout (EricGuo5513/HumanML3D ``README.md``, "Data Structure")::

    new_joint_vecs/{id}.npy   (T, 263) float32 features at HML_FPS
    new_joints/{id}.npy       (T, 22, 3) joint positions, metres
    texts/{id}.txt            caption#tok/POS ...#start#end lines
    audio_features/{id}.npy   (T, A) one row per feature frame
    new_joint_vecs_hands/{id}.npy  (T, 623) body + hands features (``--hands``)
    new_joints_hands/{id}.npy      (T, 52, 3) their joints, metres (``--hands``)
    Mean_hands.npy, Std_hands.npy  (623,) their statistics, same clips as Mean.npy (``--hands``)
    Mean.npy, Std.npy         (263,) statistics of the train split
    train.txt val.txt test.txt train_val.txt all.txt   ids, one per line: the training clips
                              (slices {id}_slice{k} when the converter slices)
    full_train.txt full_val.txt full_test.txt full_all.txt   ids of the whole sequences
                              (what the evaluation scores)
    index.csv errors.csv manifest.json                 provenance
    .motionkit/               run state of the converter (resume markers, lock)
"""

from __future__ import annotations

#: Frame rate of every array in a HumanML3D-layout folder.
HML_FPS = 20.0

FEATURES_DIR = "new_joint_vecs"
JOINTS_DIR = "new_joints"
TEXTS_DIR = "texts"
AUDIO_DIR = "audio_features"
#: The 52-joint body + hands representation beside the 263 (``convert ... --hands``).
HANDS_FEATURES_DIR = "new_joint_vecs_hands"
HANDS_JOINTS_DIR = "new_joints_hands"
HANDS_MEAN_FILE = "Mean_hands.npy"
HANDS_STD_FILE = "Std_hands.npy"
#: Hidden folder of the converter's run state inside an output folder.
STATE_DIR = ".motionkit"
#: Splits with a list of their own (``{split}.txt``).
SPLITS = ("train", "val", "test")
#: Other lists: every split joined, and train + val.
ALL_LIST = "all.txt"
TRAIN_VAL_LIST = "train_val.txt"
#: Prefix of the lists of whole sequences (``full_test.txt``...), next to the training lists.
FULL_PREFIX = "full_"


def full_list(name: str) -> str:
    """File name of the whole-sequence list of a split or list name: ``"test"`` -> ``"full_test.txt"``."""
    return f"{FULL_PREFIX}{name}.txt"


MEAN_FILE = "Mean.npy"
STD_FILE = "Std.npy"
INDEX_FILE = "index.csv"
ERRORS_FILE = "errors.csv"
MANIFEST_FILE = "manifest.json"
