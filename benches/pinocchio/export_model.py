"""Export a URDF's Pinocchio models (fixed base, free-flyer base) as text for bench.cpp --model.
usage: export_model.py ROBOT.urdf OUT_PREFIX [FRAME]   -> OUT_PREFIX_fixed.txt, OUT_PREFIX_floating.txt
(with FRAME, a last line `frame NAME PARENT_JOINT R(9) t(3)`: the link whose Jacobian and
contact the extended benchmark times).
One line per joint: name parent type ax ay az R(9, row-major) t(3), then its body inertia as
Pinocchio's URDF parser merged it: mass lever(3) I(6: xx xy yy xz yz zz) about the CoM."""
import sys
import numpy as np
import pinocchio as pin

def write(model, path, frame=None):
    with open(path, "w") as f:
        f.write(f"joints {model.njoints - 1}\n")
        for i in range(1, model.njoints):
            j = model.joints[i]; kind = j.shortname(); ax = [0.0, 0.0, 0.0]
            if "Unaligned" in kind: ax = list(j.extract().axis)
            M = model.jointPlacements[i]; I = model.inertias[i]; S = I.inertia
            f.write(" ".join([model.names[i], str(model.parents[i]), kind] + [repr(float(x)) for x in ax]
                             + [repr(float(x)) for x in M.rotation.reshape(-1)] + [repr(float(x)) for x in M.translation]
                             + [repr(float(I.mass))] + [repr(float(x)) for x in I.lever]
                             + [repr(float(S[0, 0])), repr(float(S[0, 1])), repr(float(S[1, 1])), repr(float(S[0, 2])), repr(float(S[1, 2])), repr(float(S[2, 2]))]) + "\n")
        if frame:
            fr = model.frames[model.getFrameId(frame)]
            f.write(" ".join(["frame", frame, str(fr.parentJoint)] + [repr(float(x)) for x in fr.placement.rotation.reshape(-1)]
                             + [repr(float(x)) for x in fr.placement.translation]) + "\n")

xml = open(sys.argv[1]).read()
frame = sys.argv[3] if len(sys.argv) > 3 else None
write(pin.buildModelFromXML(xml), sys.argv[2] + "_fixed.txt", frame)
write(pin.buildModelFromXML(xml, pin.JointModelFreeFlyer()), sys.argv[2] + "_floating.txt", frame)
