"""Writes robots/urdf/half_cheetah.urdf from the compiled MuJoCo model in tests/data/mujoco/facts.json
(masses, centres of mass, principal inertias, geoms, joints, gears). Run from the workspace root:

    python tools/mujoco_traces/cheetah_urdf.py
"""
import json, math
d = json.load(open('tests/data/mujoco/facts.json'))['half_cheetah']
bodies = {b['name']: b for b in d['bodies']}
joints = {j['name']: j for j in d['joints']}
acts = {a['joint']: a for a in d['actuators']}
geoms = [g for g in d['geoms'] if g['body'] != 'world']

def quat_to_rpy(q):
    w, x, y, z = q
    # URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll)
    sinr = 2 * (w * x + y * z); cosr = 1 - 2 * (x * x + y * y)
    roll = math.atan2(sinr, cosr)
    sinp = 2 * (w * y - z * x)
    pitch = math.copysign(math.pi / 2, sinp) if abs(sinp) >= 1 else math.asin(sinp)
    siny = 2 * (w * z + x * y); cosy = 1 - 2 * (y * y + z * z)
    yaw = math.atan2(siny, cosy)
    return roll, pitch, yaw

def f(v):
    s = repr(round(float(v), 12))
    if s in ('-0.0',): s = '0'
    return s.rstrip('0').rstrip('.') if '.' in s and 'e' not in s else s

def v3(v): return ' '.join(f(x) for x in v)
def rpy(q):
    w, x, y, z = q
    if abs(x) < 1e-12 and abs(z) < 1e-12:
        return '0 ' + f(2 * math.atan2(y, w)) + ' 0'
    r = quat_to_rpy(q)
    return v3([0.0 if abs(a) < 1e-12 else a for a in r])

color = {'torso': '0.8 0.6 0.4 1', 'head': '0.8 0.6 0.4 1', 'bthigh': '0.8 0.6 0.4 1', 'fthigh': '0.8 0.6 0.4 1'}
out = ['<?xml version="1.0"?>',
'<!-- HalfCheetah, transcribed from gymnasium 1.4.0 envs/mujoco/assets/half_cheetah.xml (MIT; model from OpenAI gym',
'     and DeepMind MuJoCo). Masses, centres of mass and principal inertias are the values MuJoCo computes from the',
'     capsules at density 1000 scaled to settotalmass="14" (read off the compiled model, tests/data/mujoco/facts.json).',
'     Capsules: <capsule length> is the cylinder part (2 x MuJoCo half-length), along the collision frame z axis as',
'     MuJoCo\'s. Joint <limit effort> is the motor gear (ctrlrange [-1, 1], so gear = peak torque, N m).',
'     MuJoCo joint fields URDF lacks (stiffness, armature, spring reference 0) are comments on each joint; sim/src/cheetah.rs',
'     holds them in its JOINT_PASSIVE table. The planar root (MuJoCo rootx/rootz/rooty slides and hinge at the torso',
'     origin) is the chain world -> rootx_link -> rootz_link -> torso through two massless links. -->',
'<robot name="half_cheetah">',
'  <link name="world"/>',
'  <joint name="rootx" type="prismatic"><parent link="world"/><child link="rootx_link"/><origin xyz="0 0 0.7" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-1000" upper="1000" effort="0" velocity="1000"/><dynamics damping="0"/><!-- stiffness 0, armature 0 --></joint>',
'  <link name="rootx_link"><inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>',
'  <joint name="rootz" type="prismatic"><parent link="rootx_link"/><child link="rootz_link"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1000" upper="1000" effort="0" velocity="1000"/><dynamics damping="0"/><!-- stiffness 0, armature 0 --></joint>',
'  <link name="rootz_link"><inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>',
'  <joint name="rooty" type="continuous"><parent link="rootz_link"/><child link="torso"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><dynamics damping="0"/><!-- stiffness 0, armature 0 --></joint>',
]
order = ['torso', 'bthigh', 'bshin', 'bfoot', 'fthigh', 'fshin', 'ffoot']
for name in order:
    b = bodies[name]
    if name != 'torso':
        j = joints[name]; a = acts[name]
        out.append(f'  <joint name="{name}" type="revolute"><parent link="{b["parent"]}"/><child link="{name}"/>'
                   f'<origin xyz="{v3(b["pos"])}" rpy="0 0 0"/><axis xyz="{v3(j["axis"])}"/>'
                   f'<limit lower="{f(j["range"][0])}" upper="{f(j["range"][1])}" effort="{f(a["gear"][0])}" velocity="100"/>'
                   f'<dynamics damping="{f(j["damping"][0])}"/>'
                   f'<!-- stiffness {f(j["stiffness"])}, spring reference 0, armature {f(j["armature"][0])}, gear {f(a["gear"][0])} --></joint>')
    out.append(f'  <link name="{name}">')
    I = b['inertia']
    out.append(f'    <inertial><origin xyz="{v3(b["ipos"])}" rpy="{rpy(b["iquat"])}"/><mass value="{f(b["mass"])}"/>'
               f'<inertia ixx="{f(I[0])}" ixy="0" ixz="0" iyy="{f(I[1])}" iyz="0" izz="{f(I[2])}"/></inertial>')
    for g in geoms:
        if g['body'] != name: continue
        r, hl = g['size'][0], g['size'][1]
        geo = f'<geometry><capsule radius="{f(r)}" length="{f(2*hl)}"/></geometry>'
        org = f'<origin xyz="{v3(g["pos"])}" rpy="{rpy(g["quat"])}"/>'
        rgba = '0.9 0.6 0.6 1' if g['name'] in ('bshin', 'bfoot', 'fshin', 'ffoot') else '0.8 0.6 0.4 1'
        out.append(f'    <visual name="{g["name"]}">{org}{geo}<material name="{g["name"]}_mat"><color rgba="{rgba}"/></material></visual>')
        out.append(f'    <collision name="{g["name"]}">{org}{geo}</collision>')
    out.append('  </link>')
out.append('</robot>')
open('robots/urdf/half_cheetah.urdf', 'w').write('\n'.join(out) + '\n')
