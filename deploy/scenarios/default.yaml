# The bundled default scenario: what `circumnav run` does with no arguments.
# A 6x6 lattice of square obstacles (the paper's Fig 8a family), ten point robots exploring
# distinguishable obstacles with backtracking height 1.
name: default
map: {generate: grid, obstacles: 36, seed: 0}
robots: 10
strategy: distinguishable
backtrack: 1
seed: 0
clock: virtual
robots_per_process: 5
