# Example joint-description overrides for the Quaternius knight (KnightCharacter__*.bvh).
# `anyrig bvh describe FILE -o joints.yaml` writes the full file in this format; keep only the
# joints you change. A plain string replaces the sentence; a map changes fields, and the
# sentence is recomposed from them unless `text` is given too. Unknown keys are errors.
format: anyrig-joint-descriptions/1
rig: KnightCharacter
joints:
  # The source names the left hand's thumb Thumb_R; the describer already follows the limb
  # (left) and flags the name. Stating it here documents the decision for this rig.
  Thumb_R: {side: left, part: arm, segment: digit, digit: 1, level: tip, role: "it opposes the fingers to grip"}
  Thumb2_R: {side: left, part: arm, segment: digit, digit: 1, level: tip, role: "it opposes the fingers to grip"}
  # A sentence of your own, used as is.
  Head: "head inside a closed helmet, on the body's center line, it aims the face and looks around"
