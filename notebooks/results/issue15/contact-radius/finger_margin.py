"""Can the simulated finger be made sharp? Bullet's collision margin on the distal link.

The distal link is a URDF box, which Bullet rounds by its collision margin (1 mm: a sharp
edge 0.414 mm and a corner 0.732 mm inside the box, ``FingerSpec.edge_radius``). This script
asks pybullet to set the link's margin (``changeDynamics(collisionMargin=...)``) and measures
again, with a 5 mm ball placed touching the sharp box at a face, an edge and a corner, how far
the simulated link is from it (``getClosestPoints``). If the margin took, the gaps would fall
to ``m (sqrt k - 1)``.

Run: .venv/bin/python notebooks/results/issue15/contact-radius/finger_margin.py
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from sim.world import World


def gaps(margin: float | None) -> list[float]:
    """Gap [mm] from the simulated link to a ball touching the sharp box: face, edge, corner."""
    w = World([{"kind": "sphere", "radius": 0.025, "position": [0.8, 0.5]}])
    try:
        cid = w.client
        link = next(k for k, v in w.link_names.items() if v == w.spec.DISTAL)
        if margin is not None:
            pb.changeDynamics(w.robot, link, collisionMargin=margin, physicsClientId=cid)
        state = pb.getLinkState(w.robot, link, computeForwardKinematics=True, physicsClientId=cid)
        p = np.asarray(state[0])
        R = np.asarray(pb.getMatrixFromQuaternion(state[1])).reshape(3, 3)
        half = 0.5 * np.asarray(w.spec.distal.size)
        ball = pb.createCollisionShape(pb.GEOM_SPHERE, radius=0.005, physicsClientId=cid)
        out = []
        for corner in ([1, 0, 0], [1, 1, 0], [1, 1, 1]):
            c = np.asarray(corner, float)
            u = c / np.linalg.norm(c)
            at = (R @ (c * half + 0.005 * u) + p).tolist()
            body = pb.createMultiBody(0, ball, basePosition=at, physicsClientId=cid)
            pb.performCollisionDetection(physicsClientId=cid)
            out.append(1000 * min(q[8] for q in pb.getClosestPoints(
                w.robot, body, 0.01, linkIndexA=link, physicsClientId=cid)))
            pb.removeBody(body, physicsClientId=cid)
        return out
    finally:
        w.close()


def main() -> None:
    """Print the gaps as loaded and with two smaller margins asked for."""
    print("| margin asked [mm] | face gap [mm] | edge gap [mm] | corner gap [mm] |")
    print("|---|---|---|---|")
    for m in (None, 0.0002, 0.00005):
        f, e, c = gaps(m)
        asked = "(as loaded)" if m is None else f"{1000 * m:.2f}"
        print(f"| {asked} | {round(f, 3) + 0.0:.3f} | {e:.3f} | {c:.3f} |")


if __name__ == "__main__":
    main()
