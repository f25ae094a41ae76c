// plant_emulator: the flexible AMB-rotor plant (12 flexible modes, ZOH at Ts = 50 us, per unit) on
// the state-space MAC engine (Table IV). One update_i computes y[k] = C x[k] + D u[k] and
// x[k+1] = A x[k] + B u[k] from the program images gen/emit.py compiles out of plant.json:
//     {IMAGE_DIR}/prog_lane<n>.memh   (n = 0 .. LANES-1; IMAGE_DIR = build/model/plant_emulator/lanes<LANES>)
// Inputs u (coil currents, disturbances, ...) and outputs y (sensor positions, ...) are per-unit
// words in the engine's variable format: 24-bit signed, 22 fractional bits. Their order is that of
// the "inputs" and "outputs" lists of IMAGE_DIR/program.json. See mac_engine.sv for timing and
// the logical variable addresses of var_addr_i (state i = i, input i = 0x80 + i, output i = 0xC0 + i).
module plant_emulator #(
  parameter int LANES = 1,
  parameter int PROG_DEPTH = amb_pkg::PlantProgramDepth,
  parameter IMAGE_DIR = ".",
  localparam int AddrBits = amb_pkg::AddressBits,
  localparam int InstrBits = amb_pkg::InstructionBits,
  localparam int PcBits = $clog2(PROG_DEPTH),
  localparam int LaneBits = (LANES > 1) ? $clog2(LANES) : 1
) (
  input  logic                 clk_i,
  input  logic                 rst_ni,
  // one ZOH update per pulse, taken while idle
  input  logic                 update_i,
  output logic                 busy_o,
  output logic                 done_o,
  output logic [15:0]          update_clocks_o,     // clocks of the last update
  output logic [31:0]          saturation_count_o,
  output logic                 conflict_o,
  // y[k] as it is written (outputs first: long before x[k+1] is complete)
  output logic                 output_valid_o,
  output logic [5:0]           output_index_o,
  output logic [23:0]          output_word_o,
  // host access to u[k] (write), x[k] and y[k] (read), idle only
  output logic                 var_ready_o,
  input  logic                 var_en_i,
  input  logic                 var_we_i,
  input  logic [AddrBits-1:0]  var_addr_i,
  input  logic [23:0]          var_wdata_i,
  output logic [23:0]          var_rdata_o,
  // host rewrite of the model (e.g. the gyroscopic terms over rotor speed), any time
  input  logic                 prog_en_i,
  input  logic                 prog_we_i,
  input  logic [LaneBits-1:0]  prog_lane_i,
  input  logic [PcBits-1:0]    prog_addr_i,
  input  logic [InstrBits-1:0] prog_wdata_i,
  output logic [InstrBits-1:0] prog_rdata_o
);

  logic unused_bank, unused_prog_bank, unused_swap_pending;
  logic [31:0] unused_swap_count;

  mac_engine #(
    .LANES              (LANES),
    .PROG_DEPTH         (PROG_DEPTH),
    .INDEX_BITS         (AddrBits - 1),
    .PROG_INIT_PREFIX   ({IMAGE_DIR, "/prog_lane"})
  ) u_engine (
    .clk_i              (clk_i),
    .rst_ni             (rst_ni),
    .start_i            (update_i),
    .busy_o             (busy_o),
    .done_o             (done_o),
    .run_clocks_o       (update_clocks_o),
    .saturation_count_o (saturation_count_o),
    .conflict_o         (conflict_o),
    .bank_o             (unused_bank),
    .out_valid_o        (output_valid_o),
    .out_index_o        (output_index_o),
    .out_word_o         (output_word_o),
    .var_ready_o        (var_ready_o),
    .var_en_i           (var_en_i),
    .var_we_i           (var_we_i),
    .var_addr_i         (var_addr_i),
    .var_wdata_i        (var_wdata_i),
    .var_rdata_o        (var_rdata_o),
    .prog_en_i          (prog_en_i),
    .prog_we_i          (prog_we_i),
    .prog_lane_i        (prog_lane_i),
    .prog_addr_i        (prog_addr_i),
    .prog_wdata_i       (prog_wdata_i),
    .prog_rdata_o       (prog_rdata_o),
    // one program bank (PROG_BANKS = 1): the rewrite reaches the running model
    .prog_swap_i        (1'b0),
    .prog_swap_at_i     (1'b0),
    .prog_bank_o        (unused_prog_bank),
    .prog_swap_pending_o(unused_swap_pending),
    .prog_swap_count_o  (unused_swap_count)
  );

endmodule
