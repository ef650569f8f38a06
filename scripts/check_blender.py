# Imports BVH files with Blender's own importer and checks what it built (run by
# scripts/check_blender.sh as `blender -b --factory-startup --python THIS -- CASES.tsv`).
# Each line of CASES.tsv: name, joints, frames, keep-layout file, portable file. For both files
# the armature must have `joints` bones and an action of `frames` frames; the two files must
# give Blender the same world joint positions (they are one motion in two layouts).
import builtins
import json
import math
import sys

import bpy
import io_anim_bvh.import_bvh


def _open_without_universal_newlines(path, mode='r', *args, **kwargs):
    return builtins.open(path, mode.replace('U', ''), *args, **kwargs)


# Debian's Blender 3.4 runs on Python 3.11, where open() no longer takes mode 'rU', which its
# BVH importer still passes; the importer is otherwise unchanged.
io_anim_bvh.import_bvh.open = _open_without_universal_newlines


def import_bvh(path):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_anim.bvh(filepath=path, global_scale=1.0, frame_start=1, use_fps_scale=False,
                            update_scene_fps=False, update_scene_duration=True,
                            rotate_mode='NATIVE', axis_forward='-Z', axis_up='Y')
    armatures = [o for o in bpy.context.scene.objects if o.type == 'ARMATURE']
    if len(armatures) != 1:
        raise RuntimeError('%d armatures' % len(armatures))
    return armatures[0]


def frame_count(armature):
    action = armature.animation_data.action if armature.animation_data else None
    if action is None:
        return 0
    start, end = action.frame_range
    return int(round(end - start)) + 1


def heads(armature, frame):
    bpy.context.scene.frame_set(frame)
    world = armature.matrix_world
    return {b.name: world @ b.head for b in armature.pose.bones}


def main():
    cases_path = sys.argv[sys.argv.index('--') + 1]
    failures = 0
    for line in open(cases_path):
        name, joints, frames, keep_path, portable_path = line.rstrip('\n').split('\t')
        joints, frames = int(joints), int(frames)
        result = {'file': name, 'joints': joints, 'frames': frames}
        try:
            positions = {}
            for mode, path in (('keep', keep_path), ('portable', portable_path)):
                armature = import_bvh(path)
                bones, got_frames = len(armature.data.bones), frame_count(armature)
                result[mode] = {'bones': bones, 'frames': got_frames}
                if bones != joints or got_frames != frames:
                    raise RuntimeError('%s: %d bones, %d frames' % (mode, bones, got_frames))
                probe = sorted({1, max(1, frames // 2), frames})
                positions[mode] = [heads(armature, f) for f in probe]
            # Portable names are made unique and space-free: bones are compared by name where
            # the names agree, which must be nearly all of them.
            keep, portable = positions['keep'], positions['portable']
            extent = max((max(v[i] for v in keep[0].values()) - min(v[i] for v in keep[0].values()))
                         for i in range(3))
            worst, matched = 0.0, 0
            for k_frame, p_frame in zip(keep, portable):
                for bone, head in k_frame.items():
                    if bone in p_frame:
                        worst = max(worst, (head - p_frame[bone]).length)
                        matched += 1
            if matched < 0.9 * joints * len(keep):  # a comparison of nothing proves nothing
                raise RuntimeError('only %d of %d bone positions matched by name'
                                   % (matched, joints * len(keep)))
            result['max_position_difference'] = worst / max(extent, 1e-9)
            if not math.isfinite(worst) or worst > 1e-3 * max(extent, 1e-9):
                raise RuntimeError('keep-layout and portable files differ by %.3g of the rig extent'
                                   % result['max_position_difference'])
            result['ok'] = True
        except Exception as error:  # report every file, then fail at the end
            result['ok'] = False
            result['error'] = str(error).strip().splitlines()[-1][:300]
            failures += 1
        print('CHECK ' + json.dumps(result), flush=True)
    print('CHECK-SUMMARY %d files, %d failed' % (sum(1 for _ in open(cases_path)), failures), flush=True)
    sys.exit(1 if failures else 0)


main()
