"""The URDF of the N-link planar chain, for robot_state_publisher and RViz's RobotModel.

Conventions (REP-103: x forward, z up):

- links ``link1`` (the head) ... ``linkN``; each link's frame sits at its front end with x
  along the link, pointing forward, so ``link1``'s frame is the head point with the head yaw
  of ``head_pose``;
- joint ``joint{i}`` (the names of ``joint_states``) sits at the rear end of ``link{i}``,
  ``(-l, 0, 0)`` in its frame, and turns ``link{i+1}`` about ``-z``: a ``joint_states``
  position ``phi_i`` gives ``theta_{i+1} = theta_i - phi_i``, as in the model;
- a fixed joint ``tail_joint`` puts a frame ``tail`` at the rear end of the last link;
- each link is a box of the link's length, its inertia at the centre of mass (the model's
  mass and yaw inertia).

No rclpy here: ``multileg urdf`` writes the file offline, sim_node publishes it.
"""

from xml.etree import ElementTree

__all__ = ['chain_urdf', 'joint_names', 'link_names']

WIDTH_FRACTION = 0.1
HEIGHT_FRACTION = 0.05


def joint_names(n_links):
    """``joint1`` ... ``joint{N-1}``: the joints of the URDF and of ``joint_states``."""
    return [f'joint{i}' for i in range(1, n_links)]


def link_names(n_links):
    """``link1`` (the head) ... ``linkN``: the links of the URDF and of ``applied_forces``."""
    return [f'link{i}' for i in range(1, n_links + 1)]


def _number(value):
    return f'{float(value):.12g}'


def _xyz(x, y=0.0, z=0.0):
    return ' '.join(_number(v) for v in (x, y, z))


def chain_urdf(params, name=None):
    """The URDF document of the chain described by ``params``.

    Parameters
    ----------
    params : multileg_ros.core.model.ChainParameters
    name : str, optional
        The robot's name (default ``multileg_chain_<N>``).

    Returns
    -------
    str
        The URDF as XML text.
    """
    n_links = params.n_links
    length = params.link_length
    robot = ElementTree.Element('robot', name=name or f'multileg_chain_{n_links}')
    material = ElementTree.SubElement(robot, 'material', name='body')
    ElementTree.SubElement(material, 'color', rgba='0.8 0.4 0.1 1')
    centre = _xyz(-0.5 * length)
    size = _xyz(length, WIDTH_FRACTION * length, HEIGHT_FRACTION * length)
    links = link_names(n_links)
    for name in links:
        link = ElementTree.SubElement(robot, 'link', name=name)
        inertial = ElementTree.SubElement(link, 'inertial')
        ElementTree.SubElement(inertial, 'origin', xyz=centre, rpy='0 0 0')
        ElementTree.SubElement(inertial, 'mass', value=_number(params.mass))
        # The model is planar: yaw inertia as given, the same about y, a thin rod about x.
        yaw = _number(params.yaw_inertia)
        ElementTree.SubElement(inertial, 'inertia', ixx=_number(1e-3 * params.yaw_inertia),
                               ixy='0', ixz='0', iyy=yaw, iyz='0', izz=yaw)
        visual = ElementTree.SubElement(link, 'visual')
        ElementTree.SubElement(visual, 'origin', xyz=centre, rpy='0 0 0')
        geometry = ElementTree.SubElement(visual, 'geometry')
        ElementTree.SubElement(geometry, 'box', size=size)
        ElementTree.SubElement(visual, 'material', name='body')
    for joint, parent, child in zip(joint_names(n_links), links[:-1], links[1:]):
        _joint(robot, joint, 'continuous', parent, child, length)
    ElementTree.SubElement(robot, 'link', name='tail')
    _joint(robot, 'tail_joint', 'fixed', links[-1], 'tail', length)
    ElementTree.indent(robot)
    return '<?xml version="1.0"?>\n' + ElementTree.tostring(robot, encoding='unicode') + '\n'


def _joint(robot, name, kind, parent, child, length):
    joint = ElementTree.SubElement(robot, 'joint', name=name, type=kind)
    ElementTree.SubElement(joint, 'parent', link=parent)
    ElementTree.SubElement(joint, 'child', link=child)
    ElementTree.SubElement(joint, 'origin', xyz=_xyz(-length), rpy='0 0 0')
    if kind != 'fixed':
        ElementTree.SubElement(joint, 'axis', xyz='0 0 -1')
