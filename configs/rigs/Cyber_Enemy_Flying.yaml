# Rig profile for the 'Cyber_Enemy_Flying' skeleton of the shared data set: a legless flier, whose up axis
# the standing intake cannot tell from its motion (its lowest point bobs, its tail stays
# level). Only the file's fact is pinned: the shared data is Y up.
name: "Cyber_Enemy_Flying"
match:
  - root: "Root"
    joints: 11
    names: ["Head","Shoulder_L","UpperArm_L"]
up: +Y
