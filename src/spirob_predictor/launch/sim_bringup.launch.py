"""Simulation bring-up on a lab machine (ROS 2 Jazzy with launch_ros):

    ros2 launch spirob_predictor sim_bringup.launch.py profile:=curl record:=true

sim_node (MuJoCo, real time) <- command_player (profile + plan) ; predictor_node (lifecycle:
configured, then activated here) publishes prediction/ensemble and prediction/markers ;
ensemble_monitor logs the tip's 90 % region ; recorder_node (optional) records the session
into a bag. Everything lives in `namespace`; every topic has one publisher (the sim's ground
truth is on sim/tendon_state and sim/markers). Parameters come from each package's
config/<node>.yaml; launch arguments override a few. Here (pip ROS, no launch) `make demo`
brings up the same nodes itself, and the tests run this file's node set
(test/launch_shim.py).
"""
import os

import launch.events
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode, Node
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from launch_ros.parameter_descriptions import ParameterValue
from lifecycle_msgs.msg import Transition


def text(argument, value_type=str):
    """A launch argument as a typed parameter (plain YAML would turn '' into null and 1 into an int)."""
    return ParameterValue(LaunchConfiguration(argument), value_type=value_type)


def params(package, node):
    """[config/<node>.yaml of `package`] if the package installs one, else []."""
    path = os.path.join(get_package_share_directory(package), 'config', f'{node}.yaml')
    return [path] if os.path.isfile(path) else []


def change_state(node, transition_id):
    return EmitEvent(event=ChangeState(lifecycle_node_matcher=launch.events.matches_action(node),
                                       transition_id=transition_id))


def generate_launch_description():
    ns = LaunchConfiguration('namespace')
    sim_time = {'use_sim_time': text('use_sim_time', bool)}
    predictor = LifecycleNode(
        package='spirob_predictor', executable='predictor_node', name='predictor_node', namespace=ns,
        output='screen', parameters=params('spirob_predictor', 'predictor_node')
        + [sim_time, {'checkpoint': text('checkpoint'), 'autostart': False}])  # this file drives the lifecycle
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='spirob', description='namespace of every node'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='sim_node publishes /clock and every other node follows it'),
        DeclareLaunchArgument('real_time_factor', default_value='1.0',
                              description='simulated s per wall s (0 = as fast as possible: use_sim_time:=true)'),
        DeclareLaunchArgument('scenario', default_value='nominal',
                              description='nominal | friction_variation | actuation_disturbance | a scenario YAML'),
        DeclareLaunchArgument('seed', default_value='0', description='seed of the scenario draw'),
        DeclareLaunchArgument('publish_camera', default_value='false', description='render camera/image_raw'),
        DeclareLaunchArgument('profile', default_value='curl', description='command profile of command_player'),
        DeclareLaunchArgument('checkpoint', default_value='', description="predictor checkpoint ('' = shipped)"),
        DeclareLaunchArgument('record', default_value='false', description='run recorder_node (records only when asked)'),
        DeclareLaunchArgument('bag', default_value='',
                              description="recorder output folder ('' = bags/recordings/spirob_<date>_<time>)"),
        Node(package='spirob_sim', executable='sim_node', name='sim_node', namespace=ns, output='screen',
             # The simulator is the clock source: it publishes /clock, it does not follow it.
             parameters=params('spirob_sim', 'sim_node')
             + [{'publish_clock': text('use_sim_time', bool), 'real_time_factor': text('real_time_factor', float),
                 'scenario': text('scenario'), 'seed': text('seed', int),
                 'publish_camera': text('publish_camera', bool)}]),
        Node(package='spirob_hardware', executable='command_player', name='command_player', namespace=ns,
             output='screen',
             parameters=params('spirob_hardware', 'command_player')
             + [sim_time, {'profile': text('profile')}]),
        predictor,
        # configure (loads and checks the checkpoint), then activate once inactive.
        RegisterEventHandler(OnStateTransition(target_lifecycle_node=predictor, goal_state='inactive',
                                               entities=[change_state(predictor, Transition.TRANSITION_ACTIVATE)])),
        change_state(predictor, Transition.TRANSITION_CONFIGURE),
        Node(package='spirob_predictor', executable='ensemble_monitor', name='ensemble_monitor', namespace=ns,
             output='screen', parameters=params('spirob_predictor', 'ensemble_monitor') + [sim_time]),
        Node(package='spirob_predictor', executable='recorder_node', name='recorder_node', namespace=ns,
             output='screen', condition=IfCondition(LaunchConfiguration('record')),
             parameters=params('spirob_predictor', 'recorder_node')
             + [sim_time, {'output': text('bag')}]),
    ])
