- robots:
  - 5
  - 10
  - 20
  - 50
  - 100
  - 200
  - 500
  backtrack:
  - 0
  - 1
  - 2
  - 3
  strategy:
  - distinguishable
  maps:
  - grid:144
  - few:30
  - chain:20
  - world
  seeds:
  - 0
  - 1
  - 2
  robots_per_process: null
  timeout: 1800.0
  wait_timeout: null
  pictures: false
  sensor_range:
  - null
  strategy_params:
  - {}
  group: ''
- robots:
  - 5
  - 10
  - 20
  - 50
  - 100
  - 200
  - 500
  backtrack:
  - 0
  strategy:
  - indistinguishable
  maps:
  - grid:144
  - few:30
  seeds:
  - 0
  - 1
  - 2
  robots_per_process: null
  timeout: 1800.0
  wait_timeout: null
  pictures: false
  sensor_range:
  - null
  strategy_params:
  - {}
  group: ''
- robots:
  - 200
  backtrack:
  - 1
  strategy:
  - distinguishable
  maps:
  - grid:225
  seeds:
  - 0
  - 1
  - 2
  robots_per_process: null
  timeout: 1800.0
  wait_timeout: null
  pictures: true
  sensor_range:
  - null
  strategy_params:
  - {}
  group: video1
- robots:
  - 576
  backtrack:
  - 1
  strategy:
  - distinguishable
  - indistinguishable
  maps:
  - grid:144
  seeds:
  - 0
  - 1
  - 2
  robots_per_process: null
  timeout: 1800.0
  wait_timeout: null
  pictures: true
  sensor_range:
  - null
  strategy_params:
  - {}
  group: video2
- robots:
  - 20
  backtrack:
  - 1
  strategy:
  - distinguishable
  - indistinguishable
  maps:
  - grid:144
  seeds:
  - 0
  - 1
  - 2
  robots_per_process: null
  timeout: 1800.0
  wait_timeout: null
  pictures: false
  sensor_range:
  - null
  - 1.5
  - 2.0
  - 3.0
  - 4.0
  - 6.0
  - 8.0
  - 12.0
  strategy_params:
  - {}
  group: range
- robots:
  - 5
  - 20
  - 100
  backtrack:
  - 1
  - 2
  - 3
  strategy:
  - distinguishable
  maps:
  - grid:144
  - chain:20
  - world
  seeds:
  - 0
  - 1
  - 2
  robots_per_process: null
  timeout: 1800.0
  wait_timeout: null
  pictures: false
  sensor_range:
  - null
  strategy_params:
  - gather: subtree
  group: gather-subtree
- robots:
  - 5
  - 20
  - 100
  backtrack:
  - 0
  - 1
  strategy:
  - distinguishable
  maps:
  - grid:144
  - few:30
  - chain:20
  - world
  seeds:
  - 0
  - 1
  - 2
  robots_per_process: null
  timeout: 1800.0
  wait_timeout: null
  pictures: false
  sensor_range:
  - null
  strategy_params:
  - share_met: false
  group: share-off
- robots:
  - 5
  - 20
  - 100
  backtrack:
  - 0
  strategy:
  - indistinguishable
  maps:
  - grid:144
  - few:30
  seeds:
  - 0
  - 1
  - 2
  robots_per_process: null
  timeout: 1800.0
  wait_timeout: null
  pictures: false
  sensor_range:
  - null
  strategy_params:
  - return_when_needed: false
  group: return-always
