"""Hardware bring-up on the lab PC (ROS 2 Jazzy with launch_ros, SocketCAN can0 up at 1 Mbit/s):

    ros2 launch spirob_hardware hardware_bringup.launch.py profile:=hw_test_1 channel:=can0

and without hardware (here, or anywhere):

    ros2 launch spirob_hardware hardware_bringup.launch.py emulate:=true

j60_driver_node (lifecycle: configured, then activated here) drives the two J60 motors from
tendon_command; a camera driver publishes camera/image_raw (optional v4l2_camera here, or
camera_node's own `device`); camera_node tracks the markers and publishes joint_states;
command_player plays the profile; predictor_node (lifecycle, activated here), ensemble_monitor
and (optionally) recorder_node run on the same topics. Everything lives in `namespace`.

`emulate:=true`: the J60 emulator runs inside the driver's process on python-can's `virtual`
bus (interface and channel default to virtual / spirob_j60 then), and sim_node stands in for
the robot and the camera: driven by what the driver put on the bus (tendon_command_applied),
it renders camera/image_raw for camera_node; its own joint states go to sim/joint_states and
its ground truth to sim/tendon_state and sim/markers, so every topic has one publisher.
"""
import os

import launch.events
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import LifecycleNode, Node
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from launch_ros.parameter_descriptions import ParameterValue
from lifecycle_msgs.msg import Transition


def text(argument, value_type=str):
    """A launch argument as a typed parameter (plain YAML would turn '' into null and 1 into an int)."""
    return ParameterValue(LaunchConfiguration(argument), value_type=value_type)


def if_emulated(emulated, real):
    """A default that depends on `emulate` (a substitution, evaluated at launch)."""
    return PythonExpression(["'", emulated, "' if '", LaunchConfiguration('emulate'), "'.lower() == 'true' else '",
                             real, "'"])


def params(package, node):
    """[config/<node>.yaml of `package`] if the package installs one, else []."""
    path = os.path.join(get_package_share_directory(package), 'config', f'{node}.yaml')
    return [path] if os.path.isfile(path) else []


def change_state(node, transition_id):
    return EmitEvent(event=ChangeState(lifecycle_node_matcher=launch.events.matches_action(node),
                                       transition_id=transition_id))


def generate_launch_description():
    ns = LaunchConfiguration('namespace')
    emulated = IfCondition(LaunchConfiguration('emulate'))
    driver = LifecycleNode(
        package='spirob_hardware', executable='j60_driver_node', name='j60_driver', namespace=ns, output='screen',
        parameters=params('spirob_hardware', 'j60_driver')
        + [{'interface': text('interface'), 'channel': text('channel'), 'emulate': text('emulate', bool),
            'autostart': False}])  # this file drives the lifecycle
    predictor = LifecycleNode(
        package='spirob_predictor', executable='predictor_node', name='predictor_node', namespace=ns,
        output='screen',
        parameters=params('spirob_predictor', 'predictor_node') + [{'checkpoint': text('checkpoint'),
                                                                    'autostart': False}])
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='spirob', description='namespace of every node'),
        DeclareLaunchArgument('emulate', default_value='false',
                              description='no hardware: the J60 emulator, and sim_node rendering the camera'),
        DeclareLaunchArgument('interface', default_value=if_emulated('virtual', 'socketcan'),
                              description='python-can interface (socketcan; virtual with emulate)'),
        DeclareLaunchArgument('channel', default_value=if_emulated('spirob_j60', 'can0'),
                              description='CAN channel of the J60 motors (can0; spirob_j60 with emulate)'),
        DeclareLaunchArgument('profile', default_value='hw_test_1', description='command profile of command_player'),
        DeclareLaunchArgument('checkpoint', default_value='', description="predictor checkpoint ('' = shipped)"),
        DeclareLaunchArgument('camera_driver', default_value='false',
                              description='start v4l2_camera_node publishing camera/image_raw'),
        DeclareLaunchArgument('record', default_value='false', description='run recorder_node (records only when asked)'),
        DeclareLaunchArgument('bag', default_value='',
                              description="recorder output folder ('' = bags/recordings/spirob_<date>_<time>)"),
        driver,
        # configure at start; activate once configured (a failed configure leaves the motors off).
        RegisterEventHandler(OnStateTransition(target_lifecycle_node=driver, goal_state='inactive',
                                               entities=[change_state(driver, Transition.TRANSITION_ACTIVATE)])),
        change_state(driver, Transition.TRANSITION_CONFIGURE),
        Node(package='v4l2_camera', executable='v4l2_camera_node', name='camera', namespace=ns, output='screen',
             condition=IfCondition(LaunchConfiguration('camera_driver')),
             remappings=[('image_raw', 'camera/image_raw')]),
        # emulate: the simulated robot, driven by the commands that went on the (virtual) bus, is the camera.
        Node(package='spirob_sim', executable='sim_node', name='sim_node', namespace=ns, output='screen',
             condition=emulated,
             parameters=params('spirob_sim', 'sim_node') + [{'publish_camera': True}],
             remappings=[('joint_states', 'sim/joint_states'), ('tendon_command', 'tendon_command_applied')]),
        Node(package='spirob_hardware', executable='camera_node', name='camera_node', namespace=ns, output='screen',
             parameters=params('spirob_hardware', 'camera_node')
             # the sim's frames come reliable (take every one); camera drivers publish best effort
             + [{'image_reliability': if_emulated('reliable', 'best_effort')}]),
        Node(package='spirob_hardware', executable='command_player', name='command_player', namespace=ns,
             output='screen',
             parameters=params('spirob_hardware', 'command_player') + [{'profile': text('profile')}]),
        predictor,
        RegisterEventHandler(OnStateTransition(target_lifecycle_node=predictor, goal_state='inactive',
                                               entities=[change_state(predictor, Transition.TRANSITION_ACTIVATE)])),
        change_state(predictor, Transition.TRANSITION_CONFIGURE),
        Node(package='spirob_predictor', executable='ensemble_monitor', name='ensemble_monitor', namespace=ns,
             output='screen', parameters=params('spirob_predictor', 'ensemble_monitor')),
        Node(package='spirob_predictor', executable='recorder_node', name='recorder_node', namespace=ns,
             output='screen', condition=IfCondition(LaunchConfiguration('record')),
             parameters=params('spirob_predictor', 'recorder_node') + [{'output': text('bag')}]),
    ])
