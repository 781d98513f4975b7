"""Tactile fingertip sensing: the ideal reading from MuJoCo contacts and a composable noise model.

```python
sensor = TactileSensor("paper", radius=info.fingertip_radius)
sensor.reset(rng)                       # a generator derived from env.np_random
reading = sensor(ideal_reading(model, data, info), t=data.time)
```
"""

from reflex_envs.sensors.detection import ContactProbability, Dropout, FalsePositive, MinForce
from reflex_envs.sensors.ideal import Fingertips, ideal_reading
from reflex_envs.sensors.measurement_noise import ForceNoise, LocationNoise
from reflex_envs.sensors.noise import PRESETS, TactileNoise, make_tactile_noise
from reflex_envs.sensors.noise_scale import check_noise_scale, scale_noise
from reflex_envs.sensors.reading import TactileReading
from reflex_envs.sensors.sensing_area import (
    PHI_RANGE_RAD,
    THETA_RANGE_RAD,
    angles_from_point,
    point_from_angles,
)
from reflex_envs.sensors.sensor import TactileSensor
from reflex_envs.sensors.stage import Stage, StageSpec
from reflex_envs.sensors.timing import SENSOR_RATE_HZ, Latency, SampleHold

__all__ = [
    "PHI_RANGE_RAD",
    "PRESETS",
    "SENSOR_RATE_HZ",
    "THETA_RANGE_RAD",
    "ContactProbability",
    "Dropout",
    "FalsePositive",
    "Fingertips",
    "ForceNoise",
    "Latency",
    "LocationNoise",
    "MinForce",
    "SampleHold",
    "Stage",
    "StageSpec",
    "TactileNoise",
    "TactileReading",
    "TactileSensor",
    "angles_from_point",
    "check_noise_scale",
    "ideal_reading",
    "make_tactile_noise",
    "point_from_angles",
    "scale_noise",
]
