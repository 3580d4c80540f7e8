from glob import glob

from setuptools import find_packages, setup

package_name = 'spirob_predictor'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['data/*', 'physics/*.c', 'models/*.c']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='SpiRob Predict',
    maintainer_email='dev@spirob-predict.example',
    description=open('package.xml').read().split('<description>')[1].split('</description>')[0],
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'spirob-train = spirob_predictor.training.cli:main',
            'spirob-ensemble = spirob_predictor.training.ensemble:main',
            'spirob-evaluate = spirob_predictor.evaluation.cli:main',
            'spirob-tables = spirob_predictor.evaluation.tables:main',
            'recorder_node = spirob_predictor.runtime.nodes.recorder_node:main',
            'player_node = spirob_predictor.runtime.nodes.player_node:main',
            'ensemble_monitor = spirob_predictor.runtime.nodes.ensemble_monitor_node:main',
            'predictor_node = spirob_predictor.runtime.nodes.predictor_node:main',
        ],
    },
)
