# Rig profile for the 'Space_Enemy_Flying' skeleton of the shared data set: a legless flier, whose up axis
# the standing intake cannot tell from its motion (its lowest point bobs, its tail stays
# level). Only the file's fact is pinned: the shared data is Y up.
name: "Space_Enemy_Flying"
match:
  - root: "Root"
    joints: 4
    names: ["Torso","Neck","Head"]
up: +Y
