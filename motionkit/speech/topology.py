"""The skeleton graph of the FGD motion encoder (EMAGE ``VAESKConv``), in plain Python and numpy.

The encoder of PantoMatrix ``emage_evaltools/motion_encoder.py`` is a
skeleton-aware convolution network (Aberman et al., "Skeleton-aware networks
for deep motion retargeting", SIGGRAPH 2020; ``deep-motion-editing``): its
channels are grouped by **edge** (bone) of the kinematic tree, a convolution
only mixes edges that are at most two edges apart, and each stage pools pairs
of consecutive edges of a chain.  Everything here is the graph bookkeeping
that fixes the layer sizes and masks; the torch modules are in
:mod:`motionkit.speech.networks`.

Edges of an SMPL-X tree with ``J`` joints: edge 0 joins the root to a virtual
joint ``J`` (it carries the global orientation), edge ``i`` (``1 <= i < J``)
joins ``parents[i]`` to joint ``i`` and carries joint ``i``'s rotation.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse.csgraph import shortest_path

from ..exceptions import ParameterError

__all__ = ["edge_topology", "edge_neighbours", "edge_pooling", "encoder_plan", "StagePlan"]

#: Edges within this many edges of each other share a convolution (``skeleton_dist = 2``).
NEIGHBOUR_DISTANCE = 2


def edge_topology(parents) -> list:
    """Edges ``(parent, child)`` of a kinematic tree, the virtual root edge first.

    >>> edge_topology([-1, 0, 1, 1])
    [(0, 4), (0, 1), (1, 2), (1, 3)]
    """
    parents = [int(parent) for parent in np.asarray(parents).reshape(-1)]
    if len(parents) < 2 or any(not 0 <= parent < child for child, parent in enumerate(parents) if child):
        raise ParameterError(f"parents must list >= 2 joints, each parent before its child, got {parents}")
    return [(0, len(parents))] + [(parents[child], child) for child in range(1, len(parents))]


def edge_neighbours(edges, distance: int = NEIGHBOUR_DISTANCE) -> list:
    """For each edge, the edges at most ``distance`` edges away (itself included), in index order.

    Two edges are adjacent when they share a joint; distances are shortest paths
    in that line graph.

    >>> edge_neighbours([(0, 4), (0, 1), (1, 2), (2, 3)], distance=1)
    [[0, 1], [0, 1, 2], [1, 2, 3], [2, 3]]
    """
    ends = np.asarray(edges, dtype=np.int64)
    shares_joint = (ends[:, None, :, None] == ends[None, :, None, :]).any(axis=(2, 3))
    hops = shortest_path(shares_joint.astype(np.float64), unweighted=True, directed=False)
    return [np.flatnonzero(row <= distance).tolist() for row in hops]


def _chains(edges) -> list:
    """Edge chains from the root: a chain ends at a leaf or at a joint of degree > 2 (depth-first, edge order)."""
    degree = np.bincount(np.asarray(edges, dtype=np.int64).reshape(-1))
    children = {}
    for index, (parent, _) in enumerate(edges):
        children.setdefault(parent, []).append(index)
    chains, stack = [], [(0, [])]
    while stack:  # iterative form of the reference's recursive search, same visiting order
        joint, chain = stack.pop()
        if degree[joint] > 2 and joint != 0:
            chains.append(chain)
            chain = []
        if degree[joint] == 1:
            chains.append(chain)
            continue
        stack.extend((edges[index][1], chain + [index]) for index in reversed(children.get(joint, [])))
    return chains


def edge_pooling(edges, *, last: bool) -> tuple:
    """Groups of edges averaged by one pooling stage, and the edges after it.

    Every chain (see :func:`_chains`) is pooled in consecutive pairs (a chain of
    odd length keeps its first edge alone); the last stage pools each whole
    chain into one edge.

    Returns
    -------
    groups : list of list of int
        Input edges averaged into each output edge.
    new_edges : list of tuple
        ``(first joint, last joint)`` of each output edge (empty for ``last``).
    """
    groups, new_edges = [], []
    for chain in _chains(edges):
        if last:
            groups.append(chain)
            continue
        if len(chain) % 2 == 1:
            groups.append([chain[0]])
            new_edges.append(tuple(edges[chain[0]]))
            chain = chain[1:]
        for first, second in zip(chain[::2], chain[1::2]):
            groups.append([first, second])
            new_edges.append((edges[first][0], edges[second][1]))
    return groups, new_edges


class StagePlan:
    """Sizes and graph of one encoder stage (a strided skeleton convolution, then pooling).

    Attributes
    ----------
    neighbours : list of list of int
        Convolution neighbourhood of each input edge.
    in_per_edge, out_per_edge : int
        Channels per edge before and after the convolution.
    groups : list of list of int
        Pooling groups (input edges per output edge).
    """

    def __init__(self, edges, in_per_edge: int, out_per_edge: int, last: bool):
        self.edges = list(edges)
        self.neighbours = edge_neighbours(self.edges)
        self.in_per_edge = in_per_edge
        self.out_per_edge = out_per_edge
        self.groups, self.next_edges = edge_pooling(self.edges, last=last)

    @property
    def num_edges(self) -> int:
        return len(self.edges)

    @property
    def pools(self) -> bool:
        """Whether pooling changes the edge count (the reference skips a pooling that does not)."""
        return len(self.groups) != self.num_edges


#: EMAGE's ``Arg``: 6 channels per edge (6D rotations), channel growth per stage, 4 stages.
CHANNEL_BASE = 6
CHANNEL_GROWTH = (1, 1, 2, 1)


def encoder_plan(parents, *, channel_base: int = CHANNEL_BASE, growth=CHANNEL_GROWTH) -> list:
    """The :class:`StagePlan` of every encoder stage for a kinematic tree.

    For SMPL-X (55 joints): 55 edges x 6 channels in; the stages see 55, 35, 20
    and 20 edges with 6, 6, 12 and 12 output channels per edge (the third and
    fourth stages do not pool: every chain is one edge by then), so the latent
    has ``12 x 20 = 240`` channels.

    >>> from motionkit.skeleton import SMPLX_PARENTS
    >>> [(plan.num_edges, len(plan.groups), plan.out_per_edge) for plan in encoder_plan(SMPLX_PARENTS)]
    [(55, 35, 6), (35, 20, 6), (20, 20, 12), (20, 20, 12)]
    """
    channels = [channel_base]
    for factor in growth:
        channels.append(channels[-1] * factor)
    edges, plans = edge_topology(parents), []
    for stage in range(len(growth)):
        plan = StagePlan(edges, channels[stage], channels[stage + 1], last=stage == len(growth) - 1)
        plans.append(plan)
        edges = plan.next_edges
    return plans
