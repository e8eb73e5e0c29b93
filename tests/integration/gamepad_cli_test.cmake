# `locoman gamepad` end to end, headless and without a controller: the listing, a short live run, bad input.
# Run by ctest as: cmake -DLOCOMAN=... -DSOURCE_DIR=... -DWORK_DIR=... -P gamepad_cli_test.cmake
file(MAKE_DIRECTORY ${WORK_DIR})

include(${CMAKE_CURRENT_LIST_DIR}/cli_common.cmake)

run(0 gamepad --config problems/icub/gamepad.yaml --list)
expect_contains("SDL 2.")
expect_contains("primitive names not checked")
expect_contains("a              -> mode:walking")
expect_contains("leftshoulder   -> primitive:foot_spread_left")

# No controller here: the live loop reports device_ok 0 and ends after --duration.
run(0 gamepad --config problems/icub/gamepad.yaml --primitives foot_spread_left,foot_spread_right,return_home_left
    --duration 0.3 --rate 20)
expect_contains("device_ok 0  vx +0.000 m/s")
expect_contains("summary: connects 0, losses 0")

# Bad input: exit 2, naming file, line and key.
run(2 gamepad --config problems/icub/gamepad.yaml --primitives foot_spread_left --list)
expect_contains("gamepad.yaml:34: buttons.rightshoulder: unknown primitive 'foot_spread_right'")
file(READ ${SOURCE_DIR}/problems/icub/gamepad.yaml yaml)
string(REPLACE "  y: \"mode:standing\"" "  why: \"mode:standing\"" yaml "${yaml}")
file(WRITE ${WORK_DIR}/typo.yaml "${yaml}")
run(2 gamepad --config ${WORK_DIR}/typo.yaml --list)
expect_contains("typo.yaml:31: buttons.why: unknown button 'why'")
run(2 gamepad --config /nonexistent.yaml)
run(2 gamepad --config problems/icub/gamepad.yaml --rate 0)
