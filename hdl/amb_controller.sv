// amb_controller: the FPGA LQ controller of the AMB rotor (sections V-VI): a sample timer
// (Ts = SAMPLE_CLOCKS clocks, 5000 = 50 us at 100 MHz), ADC and reference input registers, the
// MAC engine running the discrete controller (observer (13)-(16) and regulator (18)/(19) as one
// state-space system, compiled by gen/controller_programs.py), for the compensated variant the
// force-field interpolator (inverse nonlinearity, section V-B), and DAC output registers.
//
// Numbers: every word is 24-bit signed Q1.22 per-unit (Table IV variables). The engine's inputs
// are u = [x_m (4 sensor axes), x_ref (4)]; its outputs are i_c (4 bearing axes), or with the
// compensation F_r (4) followed by the estimated bearing positions x_b (4).
//
// ---- One sample (edges counted from the tick edge T) -----------------------------------------
//   T          tick: adc_i and x_ref_i are latched, the compensation switch is sampled
//   T+1..T+8   the 8 input words are written into the engine (host variable port, 1 a clock)
//   T+8        the engine starts (S = T + 8; the last input write and the start share the edge)
//   S+e        the engine writes output row o at its edge e (hdl/mac_engine.sv timing)
//   S+e+1      compensation off: DAC register o (o < 4) is written with that word
//              compensation on: the word is collected; axis j goes to the interpolator when
//              F_r[j] and x_b[j] are both in, and its result is written to DAC register j one
//              clock after the interpolator registers it (hdl/amb_compensation.sv)
//   S+c+1      the engine's done is seen (c = its run clocks: x[k+1] is complete)
//   end        the later of S+c+1 and the last DAC write: the sample's work is over
// Counters of the last finished sample: compute_clocks_o = end - T (all the work: input load,
// MAC program, interpolation), adc_to_dac_clocks_o = (last DAC write) - T, mac_clocks_o = c.
// A tick at the end edge itself starts the next sample, so a sample fits the period when
// compute_clocks_o <= SAMPLE_CLOCKS. A tick while the work is still running is an overrun: it is
// counted (overrun_count_o) and that sample is skipped (nothing latched, nothing started), never
// mixed into the running one. A sample that ends with a DAC register not written this sample
// (program and compensation switch do not match) is counted in dac_missing_count_o.
//
// ---- Host access ---------------------------------------------------------------------------------
// Program port (prog_*): the engine's second BRAM port, at any time, into the SHADOW bank of the
// double-buffered program RAM (mac_engine PROG_BANKS = 2: every lane holds an active and a shadow
// bank of PROG_DEPTH words); the engine runs from the active bank only. The controller variant
// and its coefficients are swapped without rebuilding, and without a glitch: write the new set
// into the shadow (any time, also while samples run), then pulse prog_swap_i for one clock. The
// request is held (prog_swap_pending_o) until a sample boundary, an edge with no sample in
// progress or the end edge of one, and the banks exchange there: at the tick edge that starts a
// sample, when idle (at once), or at the end edge of the running sample. Every sample therefore
// runs entirely on one coefficient set: a request at or before the tick edge of sample k takes
// effect from sample k on, one after that edge from sample k+1 on. prog_bank_o is the active
// bank, prog_swap_count_o counts the swaps. A word written at the edge of the swap lands in the
// set that becomes active; after a swap the shadow holds the set that was active before.
// Variable port (var_*): served only while idle (var_ready_o), e.g. to clear the
// states (logical address i = state i; hdl/mac_engine.sv).
// quiescent_o: no sample in progress, engine and interpolator idle: idle clocks may be skipped
// with skip_i (amb_sample_timer: an edge counts as 1 + min(skip_clocks_i, skippable_o) clocks).
module amb_controller #(
  parameter int LANES = 1,
  // words of one program bank in each lane (two banks a lane): the lanes share the bank's words
  parameter int PROG_DEPTH = amb_pkg::ControllerProgramDepth / LANES,
  parameter int INDEX_BITS = amb_pkg::IndexBits,
  parameter PROG_INIT_PREFIX = "",       // "" = empty program RAMs (load through prog_*); else bank 0
  parameter int SAMPLE_CLOCKS = amb_pkg::SampleClocks,  // Ts = 50 us at 100 MHz
  parameter int INTERP_QUADRATIC = 0,    // 0: sum of areas (default), 1: 2nd-order surfaces
  parameter BILINEAR_TABLE_DIR = "interp/bilinear",
  parameter QUADRATIC_TABLE_DIR = "interp/quadratic",
  localparam int Axes = amb_pkg::Axes,
  localparam int VarBits = amb_pkg::VariableBits,
  localparam int AddrBits = INDEX_BITS + 1,
  localparam int InstrBits = amb_pkg::CoefficientBits + 2 * AddrBits + 2,
  localparam int PcBits = $clog2(PROG_DEPTH),
  localparam int LaneBits = (LANES > 1) ? $clog2(LANES) : 1,
  localparam int TimerBits = $clog2(SAMPLE_CLOCKS + 1),
  localparam int ClockBits = 16
) (
  input  logic                        clk_i,
  input  logic                        rst_ni,
  // operation
  input  logic                        enable_i,        // run the sample timer
  input  logic                        compensation_i,  // inverse nonlinearity on (sampled at T)
  input  logic [Axes*VarBits-1:0]     adc_i,           // x_m: sensor positions (pu), ch j at [24j +: 24]
  input  logic [Axes*VarBits-1:0]     x_ref_i,         // x_ref: reference positions (pu)
  output logic [Axes*VarBits-1:0]     dac_o,           // i_c: control currents (pu)
  output logic [Axes-1:0]             dac_strobe_o,    // DAC registers written at the last edge
  // counters (of the last finished sample, or since reset)
  output logic                        sample_done_o,   // one clock after a sample's end edge
  output logic [ClockBits-1:0]        compute_clocks_o,
  output logic [ClockBits-1:0]        adc_to_dac_clocks_o,
  output logic [ClockBits-1:0]        mac_clocks_o,
  output logic [31:0]                 sample_count_o,  // samples started
  output logic [31:0]                 overrun_count_o, // ticks dropped: the previous sample ran
  output logic [31:0]                 mac_saturation_count_o,
  output logic [31:0]                 interp_saturation_count_o,
  output logic [31:0]                 interp_clamp_count_o,
  output logic [31:0]                 dac_missing_count_o,
  output logic                        conflict_o,      // engine lane conflict (sticky, never)
  // idle skip
  output logic                        quiescent_o,
  input  logic                        skip_i,
  input  logic [TimerBits-1:0]        skip_clocks_i,
  output logic [TimerBits-1:0]        skippable_o,
  output logic [TimerBits-1:0]        sample_timer_o,
  // host variable port (idle only)
  output logic                        var_ready_o,
  input  logic                        var_en_i,
  input  logic                        var_we_i,
  input  logic [AddrBits-1:0]         var_addr_i,
  input  logic [VarBits-1:0]          var_wdata_i,
  output logic [VarBits-1:0]          var_rdata_o,
  // host program port (any time)
  input  logic                        prog_en_i,
  input  logic                        prog_we_i,
  input  logic [LaneBits-1:0]         prog_lane_i,
  input  logic [PcBits-1:0]           prog_addr_i,
  input  logic [InstrBits-1:0]        prog_wdata_i,
  output logic [InstrBits-1:0]        prog_rdata_o,
  // program banks: the port above reaches the shadow bank
  input  logic                        prog_swap_i,          // one clock: swap at the next boundary
  output logic                        prog_bank_o,          // active bank
  output logic                        prog_swap_pending_o,  // a swap request waits for a boundary
  output logic [31:0]                 prog_swap_count_o     // swaps since reset
);

  localparam int Inputs = 2 * Axes;     // x_m, x_ref
  localparam int OutIndexBits = INDEX_BITS - 1;
  localparam logic [AddrBits-1:0] InputBase = AddrBits'(2) << (INDEX_BITS - 1);   // 10iiiiii

  typedef enum logic [1:0] {
    StIdle,   // waiting for a tick
    StLoad,   // writing the input words
    StRun     // engine (and interpolator) running
  } state_e;

  // ---- sample timer --------------------------------------------------------------------------
  logic tick, quiescent;

  amb_sample_timer #(
    .SAMPLE_CLOCKS (SAMPLE_CLOCKS)
  ) u_timer (
    .clk_i         (clk_i),
    .rst_ni        (rst_ni),
    .enable_i      (enable_i),
    .idle_i        (quiescent),
    .skip_i        (skip_i),
    .skip_clocks_i (skip_clocks_i),
    .tick_o        (tick),
    .count_o       (sample_timer_o),
    .skippable_o   (skippable_o)
  );

  // ---- sequencing ----------------------------------------------------------------------------
  logic [Axes*VarBits-1:0] dac_q;
  logic [Axes-1:0]      dac_strobe_q;
  logic                 sample_done_q;
  logic [ClockBits-1:0] compute_clocks_q, adc_to_dac_clocks_q;
  logic [31:0]          sample_count_q, overrun_count_q, interp_saturation_count_q;
  logic [31:0]          interp_clamp_count_q, dac_missing_count_q;
  state_e               state_q, state_d;
  logic [2:0]           load_q;
  logic                 compensation_q;
  logic                 engine_done_q;
  logic [Axes-1:0]      dac_written_q;
  logic [ClockBits-1:0] elapsed_q, last_dac_q;
  logic [VarBits-1:0]   adc_q [Axes];
  logic [VarBits-1:0]   ref_q [Axes];

  logic engine_busy, engine_done, engine_var_ready;
  logic out_valid;
  logic [OutIndexBits-1:0] out_index;
  logic [VarBits-1:0] out_word;
  logic comp_res_valid, comp_res_saturated, comp_res_clamped, comp_settled, comp_busy;
  logic [1:0] comp_res_axis;
  logic [VarBits-1:0] comp_res_current;

  logic start_sample, overrun, sample_end, engine_finished, work_settled, engine_start;
  logic [ClockBits-1:0] elapsed_now;
  logic [Axes-1:0] dac_write, dac_written_now;
  logic [VarBits-1:0] dac_word;

  assign engine_finished = engine_done_q || engine_done;
  assign work_settled    = !compensation_q || comp_settled;
  assign sample_end      = (state_q == StRun) && engine_finished && work_settled;
  // a tick starts a sample when nothing runs (or the running one ends at this very edge)
  assign start_sample    = tick && ((state_q == StIdle) || sample_end);
  assign overrun         = tick && !start_sample;
  assign engine_start    = (state_q == StLoad) && (load_q == 3'(Inputs - 1));
  // clocks from the tick edge to this edge
  assign elapsed_now     = (&elapsed_q) ? elapsed_q : elapsed_q + 1'b1;

  always_comb begin
    state_d = state_q;
    case (state_q)
      StIdle:  if (start_sample) state_d = StLoad;
      StLoad:  if (engine_start) state_d = StRun;
      StRun:   if (start_sample) state_d = StLoad;
               else if (sample_end) state_d = StIdle;
      default: state_d = StIdle;
    endcase
  end

  // DAC writes: output rows directly, or interpolated currents (one channel an edge at most)
  for (genvar j = 0; j < Axes; j++) begin : g_dac_write
    assign dac_write[j] = compensation_q ? (comp_res_valid && (comp_res_axis == 2'(j)))
                                         : (out_valid && (out_index == OutIndexBits'(j)));
  end
  assign dac_word = compensation_q ? comp_res_current : out_word;
  assign dac_written_now = dac_written_q | dac_write;

  always_ff @(posedge clk_i or negedge rst_ni) begin
    if (!rst_ni) begin
      state_q                   <= StIdle;
      load_q                    <= '0;
      compensation_q            <= 1'b0;
      engine_done_q             <= 1'b0;
      dac_written_q             <= '0;
      elapsed_q                 <= '0;
      last_dac_q                <= '0;
      dac_strobe_q              <= '0;
      sample_done_q             <= 1'b0;
      compute_clocks_q          <= '0;
      adc_to_dac_clocks_q       <= '0;
      sample_count_q            <= '0;
      overrun_count_q           <= '0;
      interp_saturation_count_q <= '0;
      interp_clamp_count_q      <= '0;
      dac_missing_count_q       <= '0;
      dac_q                     <= '0;
    end else begin
      state_q       <= state_d;
      dac_strobe_q  <= dac_write;
      sample_done_q <= sample_end;
      for (int j = 0; j < Axes; j++) begin
        if (dac_write[j]) begin
          dac_q[j*VarBits +: VarBits] <= dac_word;
        end
      end
      if (state_q == StLoad) begin
        load_q <= load_q + 1'b1;
      end
      if (state_q != StIdle) begin
        elapsed_q <= elapsed_now;
      end
      if (engine_done) begin
        engine_done_q <= 1'b1;
      end
      dac_written_q <= dac_written_now;
      if (|dac_write) begin
        last_dac_q <= elapsed_now;
      end
      if (comp_res_valid && compensation_q) begin
        interp_saturation_count_q <= interp_saturation_count_q + 32'(comp_res_saturated);
        interp_clamp_count_q      <= interp_clamp_count_q + 32'(comp_res_clamped);
      end
      if (sample_end) begin
        compute_clocks_q    <= elapsed_now;
        adc_to_dac_clocks_q <= (|dac_write) ? elapsed_now : last_dac_q;
        if (dac_written_now != '1) begin
          dac_missing_count_q <= dac_missing_count_q + 1'b1;
        end
      end
      if (overrun) begin
        overrun_count_q <= overrun_count_q + 1'b1;
      end
      // a new sample (after the end of the last one, which the lines above have recorded)
      if (start_sample) begin
        sample_count_q <= sample_count_q + 1'b1;
        compensation_q <= compensation_i;
        load_q         <= '0;
        engine_done_q  <= 1'b0;
        dac_written_q  <= '0;
        elapsed_q      <= '0;
        last_dac_q     <= '0;
      end
    end
  end

  // ADC and reference registers (no reset: always latched before use)
  always_ff @(posedge clk_i) begin
    if (start_sample) begin
      for (int j = 0; j < Axes; j++) begin
        adc_q[j] <= adc_i[j*VarBits +: VarBits];
        ref_q[j] <= x_ref_i[j*VarBits +: VarBits];
      end
    end
  end

  // ---- the engine's variable port: input load while loading, else the host (idle only) ------
  logic                engine_var_en, engine_var_we;
  logic [AddrBits-1:0] engine_var_addr;
  logic [VarBits-1:0]  engine_var_wdata, load_word;

  assign load_word = load_q[2] ? ref_q[load_q[1:0]] : adc_q[load_q[1:0]];
  assign var_ready_o = (state_q == StIdle) && engine_var_ready;
  always_comb begin
    if (state_q == StLoad) begin
      engine_var_en    = 1'b1;
      engine_var_we    = 1'b1;
      engine_var_addr  = InputBase | AddrBits'(load_q);
      engine_var_wdata = load_word;
    end else begin
      engine_var_en    = var_en_i && var_ready_o;
      engine_var_we    = var_we_i;
      engine_var_addr  = var_addr_i;
      engine_var_wdata = var_wdata_i;
    end
  end

  // ---- the MAC engine --------------------------------------------------------------------------
  logic engine_bank;

  // a sample boundary: no sample in progress, or the end edge of one (a tick there starts the next)
  logic swap_boundary;
  assign swap_boundary = (state_q == StIdle) || sample_end;

  mac_engine #(
    .LANES              (LANES),
    .PROG_DEPTH         (PROG_DEPTH),
    .PROG_BANKS         (2),
    .INDEX_BITS         (INDEX_BITS),
    .PROG_INIT_PREFIX   (PROG_INIT_PREFIX)
  ) u_engine (
    .clk_i              (clk_i),
    .rst_ni             (rst_ni),
    .start_i            (engine_start),
    .busy_o             (engine_busy),
    .done_o             (engine_done),
    .run_clocks_o       (mac_clocks_o),
    .saturation_count_o (mac_saturation_count_o),
    .conflict_o         (conflict_o),
    .bank_o             (engine_bank),
    .out_valid_o        (out_valid),
    .out_index_o        (out_index),
    .out_word_o         (out_word),
    .var_ready_o        (engine_var_ready),
    .var_en_i           (engine_var_en),
    .var_we_i           (engine_var_we),
    .var_addr_i         (engine_var_addr),
    .var_wdata_i        (engine_var_wdata),
    .var_rdata_o        (var_rdata_o),
    .prog_en_i          (prog_en_i),
    .prog_we_i          (prog_we_i),
    .prog_lane_i        (prog_lane_i),
    .prog_addr_i        (prog_addr_i),
    .prog_wdata_i       (prog_wdata_i),
    .prog_rdata_o       (prog_rdata_o),
    .prog_swap_i        (prog_swap_i),
    .prog_swap_at_i     (swap_boundary),
    .prog_bank_o        (prog_bank_o),
    .prog_swap_pending_o(prog_swap_pending_o),
    .prog_swap_count_o  (prog_swap_count_o)
  );

  // ---- the inverse nonlinearity compensation ---------------------------------------------------
  amb_compensation #(
    .INTERP_QUADRATIC    (INTERP_QUADRATIC),
    .BILINEAR_TABLE_DIR  (BILINEAR_TABLE_DIR),
    .QUADRATIC_TABLE_DIR (QUADRATIC_TABLE_DIR),
    .OUT_INDEX_BITS      (OutIndexBits)
  ) u_compensation (
    .clk_i           (clk_i),
    .rst_ni          (rst_ni),
    .clear_i         (start_sample),
    .out_valid_i     (out_valid && compensation_q),
    .out_index_i     (out_index),
    .out_word_i      (out_word),
    .res_valid_o     (comp_res_valid),
    .res_axis_o      (comp_res_axis),
    .res_current_o   (comp_res_current),
    .res_saturated_o (comp_res_saturated),
    .res_clamped_o   (comp_res_clamped),
    .settled_o       (comp_settled),
    .busy_o          (comp_busy)
  );

  assign dac_o                     = dac_q;
  assign dac_strobe_o              = dac_strobe_q;
  assign sample_done_o             = sample_done_q;
  assign compute_clocks_o          = compute_clocks_q;
  assign adc_to_dac_clocks_o       = adc_to_dac_clocks_q;
  assign sample_count_o            = sample_count_q;
  assign overrun_count_o           = overrun_count_q;
  assign interp_saturation_count_o = interp_saturation_count_q;
  assign interp_clamp_count_o      = interp_clamp_count_q;
  assign dac_missing_count_o       = dac_missing_count_q;

  assign quiescent = (state_q == StIdle) && !engine_busy && !comp_busy;
  assign quiescent_o = quiescent;

  logic unused_bank;
  assign unused_bank = engine_bank;

endmodule
