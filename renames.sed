# Issue 27, "names": one naming rule for a description and its per-run runner, one protocol name for a plant.
# Apply ONCE, to a tree that still has the old names (not idempotent: Sensor and Plant are old names reused as new
# ones), from the repository root, then let ruff sort the imports and format:
#   git grep -lzE 'SimulatedPlant|SteppedPlant|\bPlant\b|\bENGINES\b|\bSensor\b|SensorModel|as_sensor_model|MomentumObserver|KinematicEstimator|StateEstimator|EstimatorDescription|as_state_observer|MeasurementChain' \
#     -- pbsmc_robot pbsmc_apps tests examples docs README.md | xargs -0 sed -i -E -f renames.sed
#   ruff check --fix <the changed .py files>; ruff format <the changed .py files>
# Order matters: a name is freed before it is reused.
#
# 1. The Pinocchio plant's fixed-step stepper (plant.py) is PinocchioStepper, beside MujocoStepper: "Plant" is
#    the protocol's name below. "Plant" also begins sentences ("Plant steps per control period"), so only its
#    code forms are renamed: import lines, a call or repr, a quoted or backquoted name, a dotted path, a type hint.
/\b(import|from)\b.*\bPlant\b/ s/\bPlant\b/PinocchioStepper/g
s/^(\s*)Plant,$/\1PinocchioStepper,/
s/\bPlant\b([]()`"']|:| \||, [a-z_]+:)/PinocchioStepper\1/g
s/([`.])Plant\b/\1PinocchioStepper/g
s/\b(library's|driver's|the) Plant\b/\1 PinocchioStepper/g
# 2. The protocol simulate needs of a plant is Plant (the plain noun); the engines are PinocchioPlant, MujocoPlant.
s/\bSimulatedPlant\b/Plant/g
# 3. The base class whose momentum and advance delegate to the run's stepper says so.
s/\bSteppedPlant\b/StepperBackedPlant/g
# 4. One registry: PLANT_ENGINES (ENGINES, the tuple of its keys, is deleted; where a tuple is needed: tuple(PLANT_ENGINES)).
s/\bENGINES\b/PLANT_ENGINES/g
# 5. Description / runner: the description is the plain noun the user builds, its runner is <Noun>Runner.
#    Sensor: the runner first (Sensor -> SensorRunner, not in prose such as "**Sensor**" or "Sensor models"),
#    then the description (SensorModel -> Sensor).
s/\bSensor\b([^ *]|$| \|)/SensorRunner\1/g
s/\bSensorModel\b/Sensor/g
s/\bas_sensor_model\b/as_sensor/g
#    Observers: the base description Observer, its runner interface ObserverRunner; each observer's runner.
s/\bMomentumObserver\b/StateObserverRunner/g
s/\bKinematicEstimator\b/KinematicObserverRunner/g
s/\bStateEstimator\b/ObserverRunner/g
s/\bEstimatorDescription\b/Observer/g
s/\bas_state_observer\b/as_observer/g
#    Measurement: the description Measurement, its runner MeasurementRunner.
s/\bMeasurementChain\b/MeasurementRunner/g
