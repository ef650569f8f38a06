# Rig profile for the 'cmu' skeleton; written by `anyrig bvh profile 02_01.bvh`; see skeleton/rig_profile.h.
name: "cmu"
match:
  - root: "Hips"
    joints: 31
    names: ["LHipJoint", "RightToeBase", "LeftHand", "RThumb"]
    rest_extent: [24.98943, 23.88104, 3.84322]
    extent_tolerance: 0.25
cm_per_unit: 5.644
reference_pose:
  from: pinned
  note: "02_01.bvh frame 0"
  euler_order: ZYX
  rotations:
    "Head": [-1.9275, 2.5474, 2.9723]
    "Hips": [-3.144128, -13.08167, 1.872652]
    "LHipJoint": [-7.069395, -0.564972, -1.3292]
    "LThumb": [-5.2755, 52.7512, -1.0085]
    "LeftArm": [-91.106188, 13.064686, -10.478094]
    "LeftFingerBase": [22.644506, 20.81032, 8.9277]
    "LeftFoot": [-5.817466, 18.821737, 10.96373]
    "LeftForeArm": [7.050941, -16.250902, -1.834751]
    "LeftHand": [-0.798583, -0.612304, -12.83435]
    "LeftHandIndex1": [-7.125, 0, 0]
    "LeftLeg": [-2.257276, 6.198677, 14.159697]
    "LeftShoulder": [-3.705565, -1.950685, -0.019573]
    "LeftToeBase": [0.2929, -3.48, -9.6181]
    "LeftUpLeg": [-7.015567, -3.877903, -28.397677]
    "LowerBack": [7.101417, 2.554531, 7.021194]
    "Neck": [-2.189561, 4.10468, -11.048021]
    "Neck1": [-1.852123, 5.687431, 2.672228]
    "RHipJoint": [5.290744, -3.71812, 6.57966]
    "RThumb": [0.4335, -11.4059, 0.3392]
    "RightArm": [65.262058, 19.866204, 39.511732]
    "RightFingerBase": [-26.749382, 15.690119, -8.3631]
    "RightFoot": [-1.213858, 2.148693, 4.342854]
    "RightForeArm": [-26.538758, 37.758732, -10.162772]
    "RightHand": [0.662702, -0.748012, -17.100222]
    "RightHandIndex1": [7.125, -0, 0]
    "RightLeg": [2.306303, -2.063243, 11.428569]
    "RightShoulder": [7.339909, 2.976002, 0.36969]
    "RightToeBase": [-0.0527, -1.4809, 4.0732]
    "RightUpLeg": [19.574261, 4.468051, 6.158016]
    "Spine": [1.331359, 3.767093, -1.994534]
    "Spine1": [-1.712821, 2.42749, 0.949205]
  translations:
    "Hips": [11.077051, 17.759173, -32.00017]
