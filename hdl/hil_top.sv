// hil_top: the closed loop on one chip (docs/plant_emulator.md): amb_controller and the nonlinear
// plant emulator (plant_emulator_nonlinear) on one clock, with the controller's sample timer the
// only timer. The controller's DAC words go straight into the emulator's DAC, the emulator's ADC
// words into the controller's ADC register; external_adc_i = 1 takes the ADC words from adc_i
// instead (the same chip against an outside plant, e.g. the bench's C++ plant).
//
// Emulator updates: one every SAMPLE_CLOCKS / UPDATES clocks, at the edges where the sample
// timer reads UPDATE_CLOCKS - LEAD (mod UPDATE_CLOCKS): LEAD clocks before every multiple of the
// update period, so the ADC words an update writes (~40 clocks after its edge) are in place
// before the next update boundary and hence before every tick. The update's state x[k] is the
// plant at its own edge (its DAC input is held from that edge for one period), so the controller
// samples the plant LEAD clocks before its tick (a sensor lag of LEAD x 10 ns).
//
// excitation_i: a current per DAC channel summed into the amplifiers' current reference inside the
// emulator (the summing point of a commissioning sweep: DAC code + excitation code, saturated to
// the DAC's range), words of the DAC's format (the DAC code x 2^DAC_SHIFT; 0 = none). The emulator
// registers it with dac_o at each update edge, so a value the host sets when the controller writes
// that channel reaches the plant with that write.
//
// The controller's ports keep their names and meanings (hdl/amb_controller.sv); idle-clock
// skipping is off here (the emulator works in every sample: skippable_o = 0, skip_i unused).
// The emulator's program port (emu_prog_*) rewrites its model, e.g. for another rotor speed.
module hil_top #(
  parameter int LANES = 1,
  parameter int PROG_DEPTH = amb_pkg::ControllerProgramDepth / LANES,
  parameter int INTERP_QUADRATIC = 0,
  parameter BILINEAR_TABLE_DIR = "interp/bilinear",
  parameter QUADRATIC_TABLE_DIR = "interp/quadratic",
  parameter EMU_IMAGE_DIR = "plant_emulator_nonlinear/lanes4",
  parameter EMU_TABLE_DIR = "plant_emulator_nonlinear/table",
  parameter int UPDATES = 10,            // emulator updates a sample
  parameter int LEAD = 60,              // > load (10) + the last output row (gen: outputs_ready_cycle) + 2
  parameter int DELAY = 5,
  parameter int DAC_BITS = 16,
  parameter int DAC_SHIFT = 7,
  parameter int ADC_BITS = 12,
  parameter int ADC_SHIFT = 11,
  parameter int MEAS_SCALE = 3719579,
  parameter int PROC_SCALE = 9298948,
  parameter int PROCESS_HOLD = 10,
  localparam int SampleClocks = amb_pkg::SampleClocks,
  localparam int UpdateClocks = SampleClocks / UPDATES,
  localparam int Axes = amb_pkg::Axes,
  localparam int VarBits = amb_pkg::VariableBits,
  localparam int IndexBits = amb_pkg::IndexBits,
  localparam int AddrBits = IndexBits + 1,
  localparam int InstrBits = amb_pkg::CoefficientBits + 2 * AddrBits + 2,
  localparam int PcBits = $clog2(PROG_DEPTH),
  localparam int LaneBits = (LANES > 1) ? $clog2(LANES) : 1,
  localparam int EmuLanes = 4,
  localparam int EmuPcBits = $clog2(amb_pkg::PlantProgramDepth),
  localparam int TimerBits = $clog2(SampleClocks + 1),
  localparam int ClockBits = 16
) (
  input  logic                        clk_i,
  input  logic                        rst_ni,
  // ---- the controller (amb_controller's ports)
  input  logic                        enable_i,
  input  logic                        compensation_i,
  input  logic                        external_adc_i,
  input  logic [Axes*VarBits-1:0]     adc_i,
  input  logic [Axes*VarBits-1:0]     x_ref_i,
  output logic [Axes*VarBits-1:0]     dac_o,
  output logic [Axes-1:0]             dac_strobe_o,
  output logic                        sample_done_o,
  output logic [ClockBits-1:0]        compute_clocks_o,
  output logic [ClockBits-1:0]        adc_to_dac_clocks_o,
  output logic [ClockBits-1:0]        mac_clocks_o,
  output logic [31:0]                 sample_count_o,
  output logic [31:0]                 overrun_count_o,
  output logic [31:0]                 mac_saturation_count_o,
  output logic [31:0]                 interp_saturation_count_o,
  output logic [31:0]                 interp_clamp_count_o,
  output logic [31:0]                 dac_missing_count_o,
  output logic                        conflict_o,
  output logic                        quiescent_o,
  input  logic                        skip_i,
  input  logic [TimerBits-1:0]        skip_clocks_i,
  output logic [TimerBits-1:0]        skippable_o,
  output logic [TimerBits-1:0]        sample_timer_o,
  output logic                        var_ready_o,
  input  logic                        var_en_i,
  input  logic                        var_we_i,
  input  logic [AddrBits-1:0]         var_addr_i,
  input  logic [VarBits-1:0]          var_wdata_i,
  output logic [VarBits-1:0]          var_rdata_o,
  input  logic                        prog_en_i,
  input  logic                        prog_we_i,
  input  logic [LaneBits-1:0]         prog_lane_i,
  input  logic [PcBits-1:0]           prog_addr_i,
  input  logic [InstrBits-1:0]        prog_wdata_i,
  output logic [InstrBits-1:0]        prog_rdata_o,
  input  logic                        prog_swap_i,
  output logic                        prog_bank_o,
  output logic                        prog_swap_pending_o,
  output logic [31:0]                 prog_swap_count_o,
  // ---- the emulator
  input  logic [2*VarBits-1:0]        disturbance_i,   // force at bearing A, x then y (pu)
  input  logic [Axes*VarBits-1:0]     excitation_i,    // added to the DAC words at the amplifiers' input (below)
  input  logic                        noise_en_i,
  input  logic                        seed_load_i,
  input  logic [31:0]                 seed_i,
  output logic [Axes*VarBits-1:0]     emu_adc_o,
  output logic                        emu_busy_o,
  output logic                        emu_done_o,
  output logic [15:0]                 emu_update_clocks_o,
  output logic [31:0]                 emu_dac_clip_count_o,
  output logic [31:0]                 emu_adc_clip_count_o,
  output logic [31:0]                 emu_table_clamp_count_o,
  output logic [31:0]                 emu_mac_saturation_count_o,
  output logic                        emu_conflict_o,
  output logic                        emu_output_valid_o,
  output logic [5:0]                  emu_output_index_o,
  output logic [VarBits-1:0]          emu_output_word_o,
  output logic                        emu_var_ready_o,
  input  logic                        emu_var_en_i,
  input  logic                        emu_var_we_i,
  input  logic [AddrBits-1:0]         emu_var_addr_i,
  input  logic [VarBits-1:0]          emu_var_wdata_i,
  output logic [VarBits-1:0]          emu_var_rdata_o,
  input  logic                        emu_prog_en_i,
  input  logic                        emu_prog_we_i,
  input  logic [1:0]                  emu_prog_lane_i,
  input  logic [EmuPcBits-1:0]        emu_prog_addr_i,
  input  logic [InstrBits-1:0]        emu_prog_wdata_i,
  output logic [InstrBits-1:0]        emu_prog_rdata_o
);

  logic [Axes*VarBits-1:0] adc_to_controller;
  logic [TimerBits-1:0] timer, unused_skippable;
  logic update;
  logic unused;
  assign unused = ^{skip_i, skip_clocks_i, unused_skippable};

  assign adc_to_controller = external_adc_i ? adc_i : emu_adc_o;

  // the update edges: timer = m UpdateClocks - LEAD, m = 1 .. UPDATES; the compare one clock
  // earlier, registered (off the 100 MHz path)
  logic update_next, update_q;
  always_comb begin
    update_next = 1'b0;
    for (int m = 1; m <= UPDATES; m++) begin
      if (timer == TimerBits'(m * UpdateClocks - LEAD - 1)) update_next = 1'b1;
    end
  end
  always_ff @(posedge clk_i or negedge rst_ni) begin
    if (!rst_ni) update_q <= 1'b0;
    else         update_q <= update_next && enable_i;
  end
  assign update = update_q && enable_i;

  amb_controller #(
    .LANES               (LANES),
    .PROG_DEPTH          (PROG_DEPTH),
    .INTERP_QUADRATIC    (INTERP_QUADRATIC),
    .BILINEAR_TABLE_DIR  (BILINEAR_TABLE_DIR),
    .QUADRATIC_TABLE_DIR (QUADRATIC_TABLE_DIR)
  ) u_controller (
    .clk_i                     (clk_i),
    .rst_ni                    (rst_ni),
    .enable_i                  (enable_i),
    .compensation_i            (compensation_i),
    .adc_i                     (adc_to_controller),
    .x_ref_i                   (x_ref_i),
    .dac_o                     (dac_o),
    .dac_strobe_o              (dac_strobe_o),
    .sample_done_o             (sample_done_o),
    .compute_clocks_o          (compute_clocks_o),
    .adc_to_dac_clocks_o       (adc_to_dac_clocks_o),
    .mac_clocks_o              (mac_clocks_o),
    .sample_count_o            (sample_count_o),
    .overrun_count_o           (overrun_count_o),
    .mac_saturation_count_o    (mac_saturation_count_o),
    .interp_saturation_count_o (interp_saturation_count_o),
    .interp_clamp_count_o      (interp_clamp_count_o),
    .dac_missing_count_o       (dac_missing_count_o),
    .conflict_o                (conflict_o),
    .quiescent_o               (quiescent_o),
    .skip_i                    (1'b0),
    .skip_clocks_i             (TimerBits'(0)),
    .skippable_o               (unused_skippable),
    .sample_timer_o            (timer),
    .var_ready_o               (var_ready_o),
    .var_en_i                  (var_en_i),
    .var_we_i                  (var_we_i),
    .var_addr_i                (var_addr_i),
    .var_wdata_i               (var_wdata_i),
    .var_rdata_o               (var_rdata_o),
    .prog_en_i                 (prog_en_i),
    .prog_we_i                 (prog_we_i),
    .prog_lane_i               (prog_lane_i),
    .prog_addr_i               (prog_addr_i),
    .prog_wdata_i              (prog_wdata_i),
    .prog_rdata_o              (prog_rdata_o),
    .prog_swap_i               (prog_swap_i),
    .prog_bank_o               (prog_bank_o),
    .prog_swap_pending_o       (prog_swap_pending_o),
    .prog_swap_count_o         (prog_swap_count_o)
  );
  assign skippable_o    = '0;
  assign sample_timer_o = timer;

  plant_emulator_nonlinear #(
    .LANES        (EmuLanes),
    .IMAGE_DIR    (EMU_IMAGE_DIR),
    .TABLE_DIR    (EMU_TABLE_DIR),
    .DELAY        (DELAY),
    .DAC_BITS     (DAC_BITS),
    .DAC_SHIFT    (DAC_SHIFT),
    .ADC_BITS     (ADC_BITS),
    .ADC_SHIFT    (ADC_SHIFT),
    .MEAS_SCALE   (MEAS_SCALE),
    .PROC_SCALE   (PROC_SCALE),
    .PROCESS_HOLD (PROCESS_HOLD)
  ) u_emulator (
    .clk_i                  (clk_i),
    .rst_ni                 (rst_ni),
    .update_i               (update),
    .dac_i                  (dac_o),
    .excitation_i           (excitation_i),
    .disturbance_i          (disturbance_i),
    .noise_en_i             (noise_en_i),
    .seed_load_i            (seed_load_i),
    .seed_i                 (seed_i),
    .adc_o                  (emu_adc_o),
    .busy_o                 (emu_busy_o),
    .done_o                 (emu_done_o),
    .update_clocks_o        (emu_update_clocks_o),
    .dac_clip_count_o       (emu_dac_clip_count_o),
    .adc_clip_count_o       (emu_adc_clip_count_o),
    .table_clamp_count_o    (emu_table_clamp_count_o),
    .mac_saturation_count_o (emu_mac_saturation_count_o),
    .conflict_o             (emu_conflict_o),
    .output_valid_o         (emu_output_valid_o),
    .output_index_o         (emu_output_index_o),
    .output_word_o          (emu_output_word_o),
    .var_ready_o            (emu_var_ready_o),
    .var_en_i               (emu_var_en_i),
    .var_we_i               (emu_var_we_i),
    .var_addr_i             (emu_var_addr_i),
    .var_wdata_i            (emu_var_wdata_i),
    .var_rdata_o            (emu_var_rdata_o),
    .prog_en_i              (emu_prog_en_i),
    .prog_we_i              (emu_prog_we_i),
    .prog_lane_i            (emu_prog_lane_i),
    .prog_addr_i            (emu_prog_addr_i),
    .prog_wdata_i           (emu_prog_wdata_i),
    .prog_rdata_o           (emu_prog_rdata_o)
  );

endmodule
