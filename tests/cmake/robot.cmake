# `hypercube sim robot` (docs/robot.md): the closed loop of the paper's Sec. 5.2 through the
# command. Motion capture (Fig. 12, under a second), HyperCube reconstructing (Fig. 13) and
# HyperCube closing the loop (Fig. 16, with the run written as a vector set and verified), 18.5 s
# of simulated time through the bit-exact chain in about 2 s each, and 3 s of the loop through the
# firmware on the virtual board: labels unit and cli. The whole Fig. 16 run on the virtual board
# (about 8 s) only with -DHC_ROBOT_TESTS=ON (label robot):
#   cmake -B build/x -DHC_ROBOT_TESTS=ON && ctest --test-dir build/x -L robot
option(HC_ROBOT_TESTS "Register the whole closed-loop run on the virtual board (label robot)" OFF)
set(HC_ROBOT_OUT ${CMAKE_CURRENT_BINARY_DIR}/robot_out)
set(HC_ROBOT_VECTORS ${PROJECT_SOURCE_DIR}/vectors/robot)
set(HC_ROBOT_EXPECT ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.sh)

# summary.json against limits: python3 -c "<check>" SUMMARY 'KEY.PATH<=LIMIT' 'KEY.PATH>=LIMIT' ...
set(HC_ROBOT_CHECK
    "import json,sys\nj=json.load(open(sys.argv[1]))\nok=True\nfor c in sys.argv[2:]:\n op='<=' if '<=' in c else '>='\n k,l=c.split(op)\n v=j\n for p in k.split('.'):\n  v=v[int(p)] if isinstance(v,list) else v[p]\n good=v<=float(l) if op=='<=' else v>=float(l)\n ok&=good\n print(k,v,op,l,'ok' if good else 'OUTSIDE')\nsys.exit(0 if ok else 1)")

function(hc_robot_run name label timeout toml)
  add_test(NAME robot.${name}.run
           COMMAND $<TARGET_FILE:hypercube> sim robot ${toml} -o ${HC_ROBOT_OUT}/${name}
                   --overwrite --quiet ${ARGN})
  set_tests_properties(robot.${name}.run PROPERTIES LABELS ${label} TIMEOUT ${timeout}
                       FIXTURES_SETUP robot_${name})
endfunction()
function(hc_robot_check name label)
  add_test(NAME robot.${name}.check
           COMMAND python3 -c "${HC_ROBOT_CHECK}" ${HC_ROBOT_OUT}/${name}/summary.json ${ARGN})
  set_tests_properties(robot.${name}.check PROPERTIES LABELS ${label} FIXTURES_REQUIRED robot_${name})
endfunction()

# Fig. 12: motion capture, circle with a sinusoidal heading, from a 5 cm / 10 deg offset.
hc_robot_run(fig12 unit 60 ${HC_ROBOT_VECTORS}/fig12_mocap_circle.toml)
hc_robot_check(fig12 unit tracking.rms_mm<=1 tracking.max_mm<=2 tracking.overshoot_mm.0<=1
               tracking.overshoot_mm.1<=1 tracking.heading_max_deg<=0.1)

# Bad input: exit 2, a message, nothing written.
function(hc_robot_bad name)
  add_test(NAME robot.bad_input.${name}
           COMMAND ${HC_ROBOT_EXPECT} 2 --no-path ${HC_ROBOT_OUT}/bad_${name} --
                   $<TARGET_FILE:hypercube> sim robot ${HC_ROBOT_VECTORS}/fig12_mocap_circle.toml
                   -o ${HC_ROBOT_OUT}/bad_${name} ${ARGN})
  set_tests_properties(robot.bad_input.${name} PROPERTIES LABELS unit TIMEOUT 60)
endfunction()
hc_robot_bad(unknown_key --set reference.radius=1)
hc_robot_bad(bad_feedback --set run.feedback=vicon)
hc_robot_bad(latency_too_short --set run.latency_ms=1)
hc_robot_bad(missing_sensor_scenario --set sensor.scenario=none.toml --feedback hypercube)

# Fig. 13: HyperCube reconstructs the motion-capture-controlled path (sigma within +-30 % of the
# paper's 18.6 / 13.7 mm, as tools/accuracy.sh holds the open-loop figures).
hc_robot_run(fig13 cli 300 ${HC_ROBOT_VECTORS}/fig13_reconstruction.toml)
hc_robot_check(fig13 cli hypercube.x.sigma_mm>=13.0 hypercube.x.sigma_mm<=24.2
               hypercube.y.sigma_mm>=9.6 hypercube.y.sigma_mm<=17.8 tracking.max_mm<=2)
# Fig. 16: HyperCube closes the loop; the run is also written as a vector set whose frames the
# command checks against the loop's, and which then verifies bit for bit.
hc_robot_run(fig16 cli 300 ${HC_ROBOT_VECTORS}/fig16_hypercube_loop.toml
             --vectors ${HC_ROBOT_OUT}/fig16_set)
hc_robot_check(fig16 cli tracking.rms_mm<=30 tracking.max_mm<=80 bounds.max_r.0<=0.5)
add_test(NAME robot.fig16.vector_set_verifies
         COMMAND $<TARGET_FILE:hypercube> verify --quiet ${HC_ROBOT_OUT}/fig16_set)
set_tests_properties(robot.fig16.vector_set_verifies PROPERTIES LABELS cli TIMEOUT 300
                     FIXTURES_REQUIRED robot_fig16)

# (c) The firmware on the virtual board closes the loop (HIL lockstep): every frame bit-exact with
# the host core, so the board's path is the simulation's. 3 s of the Fig. 16 run take about 2 s;
# the whole run (18.5 s, about 11 s) with -DHC_ROBOT_TESTS=ON.
if(TARGET hc_hil AND HC_FIRMWARE_ELF)
  hc_robot_run(board_3s cli 120 ${HC_ROBOT_VECTORS}/fig16_hypercube_loop.toml --feedback board
               --board ${HC_FIRMWARE_ELF} --duration 3)
  set_tests_properties(robot.board_3s.run PROPERTIES FIXTURES_REQUIRED firmware_elf)
  hc_robot_check(board_3s cli board.frames>=300 board.frames_differing_from_host_core<=0
                 board.largest_path_difference_mm<=0)
  if(HC_ROBOT_TESTS)
    hc_robot_run(board_fig16 robot 300 ${HC_ROBOT_VECTORS}/fig16_hypercube_loop.toml
                 --feedback board --board ${HC_FIRMWARE_ELF})
    set_tests_properties(robot.board_fig16.run PROPERTIES FIXTURES_REQUIRED firmware_elf)
    hc_robot_check(board_fig16 robot board.frames>=1850 board.frames_differing_from_host_core<=0
                   board.largest_path_difference_mm<=0 tracking.rms_mm<=30)
  endif()
endif()
