"""The thesis's published completion times (ms), Tables 1 to 3, for the tables' comparison column."""

TABLE1 = {  # angle_full_path, angle right from the start
    "control": [4221, 4138, 4193, 4215, 4239, 4207, 4095, 4108, 4213, 4183],
    "direct": [3957, 3874, 3896, 3901, 3875, 3941, 3899, 3910, 3813, 3980],
}
TABLE1_MEANS = {"control": 4181.2, "direct": 3904.6}

TABLE2 = {  # final reward, angle right from the start
    "no_rl": [4351, 4434, 4454, 4694, 4436, 4454, 4419, 4455, 4445, 4404],
    "control": [4401, 4510, 4438, 4561, 4509, 4432, 4542, 4479, 4593, 4582],
    "direct": [4099, 4237, 4143, 4164, 4080, 4047, 4180, 4058, 4132, 4079],
}
TABLE2_MEANS = {"no_rl": 4454.6, "control": 4504.7, "direct": 4121.9}

TABLE3 = {  # final reward, starting with the opposite angle
    "no_rl": [4555, 4556, 4511, 4583, 4523, 4538, 4557, 4514, 4561, 4639],
    "control": [4554, 4672, 4621, 4534, 4659, 4633, 4652, 4663, 4591, 4650],
    "direct": [4232, 4360, 4505, 4606, 4504, 4253, 4676, 4367, 4581, 4656],
}
TABLE3_MEANS = {"no_rl": 4553.7, "control": 4622.9, "direct": 4474.0}
