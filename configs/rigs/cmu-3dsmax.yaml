# Rig profile for the 'cmu-3dsmax' skeleton; written by `anyrig bvh profile 131_01.bvh`; see skeleton/rig_profile.h.
name: "cmu-3dsmax"
match:
  - root: "Hips"
    joints: 31
    names: ["LHipJoint", "RightToe", "LeftWrist", "RThumb"]
    rest_extent: [12.46479, 24.26704, 4.29485]
    extent_tolerance: 0.25
cm_per_unit: 5.644
reference_pose:
  from: pinned
  note: "131_01.bvh frame 0"
  euler_order: ZYX
  rotations:
    "Chest": [3.5397, 2.7957, -0.0214]
    "Chest2": [2.1107, 1.4073, 1.0403]
    "Head": [-0.1673, -0.8601, -1.0582]
    "Hips": [-5.4029, 9.8098, 10.4956]
    "LFingers": [-7.125, 0, 0]
    "LHipJoint": [0, -0, 0]
    "LThumb": [-31.6938129739, 0.735430414924, 46.1908199746]
    "LeftAnkle": [0.481, 7.4722, -17.9163]
    "LeftCollar": [0, -0, 0]
    "LeftElbow": [34.4684969088, 28.4911001324, -78.5963186584]
    "LeftHip": [-5.9433, -1.1854, -30.3108]
    "LeftKnee": [6.3664, 14.7742, 46.435]
    "LeftShoulder": [-13.7920265031, -70.3516462677, 27.4878984403]
    "LeftToe": [0.205, -2.9156, -8.0439]
    "LeftWrist": [4.86777337896, -15.1389835229, -38.2544392547]
    "Neck": [-1.7328, -1.8566, -5.9152]
    "RFingers": [7.125, -0, 0]
    "RHipJoint": [0, -0, 0]
    "RThumb": [2.70314242161, -0.179692249822, 48.7997218672]
    "RightAnkle": [-0.7022, -8.687, -21.2821]
    "RightCollar": [0, -0, 0]
    "RightElbow": [-15.9973750071, -4.08948542417, -28.5120171084]
    "RightHip": [24.3627, 1.4584, -24.6629]
    "RightKnee": [-2.8714, -10.4839, 30.5584]
    "RightShoulder": [-0.97408212691, 37.7022527805, 4.91188817061]
    "RightToe": [-4.9466, -13.3234, 40.5915]
    "RightWrist": [-17.0307454347, 15.3110995179, 27.7652886735]
    "lhand": [0, -0, 0]
    "lowerback": [2.8606, 2.1676, -1.9674]
    "lowerneck": [-2.256, -1.4134, -4.5406]
    "rhand": [0, -0, 0]
  translations:
    "Hips": [5.23, 16.9002, -33.8986]
