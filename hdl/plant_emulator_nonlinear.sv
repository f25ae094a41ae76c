// plant_emulator_nonlinear: the AMB-rotor plant as a real-time emulator (section VII, Fig. 4), with
// the converters as the pins carry them. docs/plant_emulator.md describes the model; the files it
// reads are compiled by gen/plant_emulator.py into build/model/plant_emulator_nonlinear/:
//   IMAGE_DIR/prog_lane<n>.memh   the ZOH state space at h = UPDATE period (plant_emulator, 4 lanes)
//   TABLE_DIR/*.memh              the forward force table r(i, x) = F(i, x) - (k_i i + k_x x)
//                                 (interp_bilinear, its own table; in simulation the plusarg
//                                 +emulator_table_dir=DIR overrides TABLE_DIR)
// Words are 24-bit signed Q1.22 per unit everywhere (Table IV variables).
//
// ---- One update (update_i, taken while idle; edges counted from the update edge U) -----------
//   U        DAC: every channel of dac_i to its DAC code (round half up at DAC_SHIFT, clipped to
//            DAC_BITS: the amplifiers' current limit) and back to a word, registered with the
//            channel's excitation_i word; the delay line of DELAY updates (the modulation delay)
//            shifts; the noise generators step (process noise when its hold ends); their words are
//            formed in U+1 .. U+3, the remainder inputs at U+4
//   U+1      the amplifiers' current reference into the delay line: DAC code + excitation code
//            (excitation_i >>> DAC_SHIFT: the host gives it on the DAC's grid, the low bits are
//            not read), saturated to DAC_BITS (never wrapped); a channel whose DAC code or sum
//            was clipped is counted once. 0 excitation: the DAC's word, bit for bit
//   U+1..10  the 10 inputs written into the engine: i_c (the word DELAY updates old), f = the
//            disturbance_i words + 0, r = the held remainder + process noise (saturated)
//   U+10     the engine starts (the last write and the start share the edge)
//   output   x_m[j] (rows 0..3): + measurement noise, ADC: code at ADC_SHIFT (round half up,
//            clipped to ADC_BITS) -> adc_o[j] three clocks after the strobe; i_m[j], x_b[j]
//            (rows 4..11) are collected
//   then     the 4 remainders r(i_m[j], x_b[j]) by the interpolator (tag j), one request every
//            other clock once all 8 words are in
//   end      engine done and 4 results in: they become the held remainder of the next update;
//            done_o for one clock, update_clocks_o = clocks from U to the end edge
// So the remainder that enters x[k+1] was evaluated at x[k-1] (one update late).
//
// Noise (noise_en_i; 0 = no noise, bit for bit): 8 xorshift32 generators (seed_load_i loads
// seed_i mixed with the stream number), one draw = the sum of its 4 bytes minus 510 (Irwin-Hall,
// std 147.8), times a scale (16 fractional bits, round half up). Streams 0..3 are measurement
// noise, a new draw every update; streams 4..7 process force on the 4 bearing axes, a new draw
// every PROCESS_HOLD updates. The C++ model (host/golden/plant_emulator_nonlinear_model.h) does
// the same integer steps.
module plant_emulator_nonlinear #(
  parameter int LANES = 4,
  parameter int PROG_DEPTH = amb_pkg::PlantProgramDepth,
  parameter IMAGE_DIR = "plant_emulator_nonlinear/lanes4",
  parameter TABLE_DIR = "plant_emulator_nonlinear/table",
  parameter int DELAY = 5,               // modulation delay in updates (>= 1)
  parameter int DAC_BITS = 16,
  parameter int DAC_SHIFT = 7,           // DAC LSB = 2^DAC_SHIFT Q1.22 LSBs
  parameter int ADC_BITS = 12,
  parameter int ADC_SHIFT = 11,
  parameter int MEAS_SCALE = 3719579,    // Q1.22 words per noise unit, 16 fractional bits
  parameter int PROC_SCALE = 9298948,
  parameter int PROCESS_HOLD = 10,       // updates a process-noise draw is held
  localparam int Axes = amb_pkg::Axes,
  localparam int VarBits = amb_pkg::VariableBits,
  localparam int AddrBits = amb_pkg::AddressBits,
  localparam int InstrBits = amb_pkg::InstructionBits,
  localparam int PcBits = $clog2(PROG_DEPTH),
  localparam int LaneBits = (LANES > 1) ? $clog2(LANES) : 1
) (
  input  logic                    clk_i,
  input  logic                    rst_ni,
  input  logic                    update_i,
  input  logic [Axes*VarBits-1:0] dac_i,          // current references, ch j at [24j +: 24]
  input  logic [Axes*VarBits-1:0] excitation_i,   // added to dac_i's codes (a commissioning sweep), same format
  input  logic [2*VarBits-1:0]    disturbance_i,  // force at bearing A, x then y (pu of F_1pu)
  input  logic                    noise_en_i,
  input  logic                    seed_load_i,    // one clock: reload the noise generators
  input  logic [31:0]             seed_i,
  output logic [Axes*VarBits-1:0] adc_o,          // ADC words of the sensors
  output logic                    busy_o,
  output logic                    done_o,
  output logic [15:0]             update_clocks_o,
  output logic [31:0]             dac_clip_count_o,    // DAC codes or their sums clipped (the current limit)
  output logic [31:0]             adc_clip_count_o,
  output logic [31:0]             table_clamp_count_o, // remainders looked up off the table
  output logic [31:0]             mac_saturation_count_o,
  output logic                    conflict_o,
  // every engine output as it is written (x_m, i_m, x_b: program.json's order)
  output logic                    output_valid_o,
  output logic [5:0]              output_index_o,
  output logic [VarBits-1:0]      output_word_o,
  // host access to the engine's variables (idle only) and program (any time: speed updates)
  output logic                    var_ready_o,
  input  logic                    var_en_i,
  input  logic                    var_we_i,
  input  logic [AddrBits-1:0]     var_addr_i,
  input  logic [VarBits-1:0]      var_wdata_i,
  output logic [VarBits-1:0]      var_rdata_o,
  input  logic                    prog_en_i,
  input  logic                    prog_we_i,
  input  logic [LaneBits-1:0]     prog_lane_i,
  input  logic [PcBits-1:0]       prog_addr_i,
  input  logic [InstrBits-1:0]    prog_wdata_i,
  output logic [InstrBits-1:0]    prog_rdata_o
);

  localparam int Inputs = 10;                  // i_c (4), f (2), r (4)
  localparam logic [AddrBits-1:0] InputBase = AddrBits'(2) << (AddrBits - 2);
  localparam int Streams = 8;
  // a scale split at bit 17 (scale = hi * 2^17 + lo, lo unsigned): two products that each fit
  // one MULT18X18D, registered apart and summed the clock after (no product into a carry chain)
  localparam logic signed [14:0] MeasHi = 15'(MEAS_SCALE >>> 17);
  localparam logic signed [17:0] MeasLo = {1'b0, 17'(MEAS_SCALE)};
  localparam logic signed [14:0] ProcHi = 15'(PROC_SCALE >>> 17);
  localparam logic signed [17:0] ProcLo = {1'b0, 17'(PROC_SCALE)};
  localparam logic signed [VarBits-1:0] VarMax = {1'b0, {(VarBits-1){1'b1}}};
  localparam logic signed [VarBits-1:0] VarMin = {1'b1, {(VarBits-1){1'b0}}};

  typedef enum logic [1:0] {StIdle, StLoad, StRun} state_e;

  // ---- helpers (no `return`: every tool here takes the function-name assignment) ---------------
  function automatic logic signed [VarBits-1:0] sat_add(input logic signed [VarBits-1:0] a,
                                                       input logic signed [VarBits-1:0] b);
    logic signed [VarBits:0] s;
    s = {a[VarBits-1], a} + {b[VarBits-1], b};
    if (s > $signed({1'b0, VarMax}))      sat_add = VarMax;
    else if (s < $signed({1'b1, VarMin})) sat_add = VarMin;
    else                                  sat_add = s[VarBits-1:0];
  endfunction

  // the converters: nearest code at 2^SHIFT (halves up), clipped to BITS, as a word again (the top
  // bit says it clipped); the parameters are constants here, so every shift is wiring
  localparam logic signed [VarBits:0] AdcHalf = (VarBits+1)'(1 << (ADC_SHIFT - 1));
  localparam logic signed [VarBits:0] AdcHi = (VarBits+1)'((1 << (ADC_BITS - 1)) - 1);
  localparam logic signed [VarBits:0] AdcLo = -(VarBits+1)'(1 << (ADC_BITS - 1));
  localparam logic signed [VarBits:0] DacHalf = (VarBits+1)'(1 << (DAC_SHIFT - 1));
  localparam logic signed [VarBits:0] DacHi = (VarBits+1)'((1 << (DAC_BITS - 1)) - 1);
  localparam logic signed [VarBits:0] DacLo = -(VarBits+1)'(1 << (DAC_BITS - 1));

  function automatic logic signed [VarBits:0] adc_round(input logic signed [VarBits-1:0] v);
    adc_round = ($signed({v[VarBits-1], v}) + AdcHalf) >>> ADC_SHIFT;
  endfunction

  function automatic logic [VarBits:0] adc_clip(input logic signed [VarBits:0] code);
    if (code > AdcHi)      adc_clip = {1'b1, VarBits'(AdcHi <<< ADC_SHIFT)};
    else if (code < AdcLo) adc_clip = {1'b1, VarBits'(AdcLo <<< ADC_SHIFT)};
    else                   adc_clip = {1'b0, VarBits'(code <<< ADC_SHIFT)};
  endfunction

  function automatic logic [VarBits:0] dac_convert(input logic signed [VarBits-1:0] v);
    logic signed [VarBits:0] code;
    code = ($signed({v[VarBits-1], v}) + DacHalf) >>> DAC_SHIFT;
    if (code > DacHi)      dac_convert = {1'b1, VarBits'(DacHi <<< DAC_SHIFT)};
    else if (code < DacLo) dac_convert = {1'b1, VarBits'(DacLo <<< DAC_SHIFT)};
    else                   dac_convert = {1'b0, VarBits'(code <<< DAC_SHIFT)};
  endfunction

  // the amplifiers' reference: the sum of two codes (the words >>> DAC_SHIFT, wiring), saturated
  // to DAC_BITS, as a word (the top bit says it saturated)
  localparam int DacCodeBits = VarBits - DAC_SHIFT;
  localparam logic signed [DacCodeBits:0] SumHi = (DacCodeBits+1)'((1 << (DAC_BITS - 1)) - 1);
  localparam logic signed [DacCodeBits:0] SumLo = -(DacCodeBits+1)'(1 << (DAC_BITS - 1));
  function automatic logic [VarBits:0] dac_sum(input logic signed [VarBits-1:0] dac,
                                               input logic signed [VarBits-1:0] exc);
    logic signed [DacCodeBits:0] code;
    code = $signed({dac[VarBits-1], dac[VarBits-1:DAC_SHIFT]}) + $signed({exc[VarBits-1], exc[VarBits-1:DAC_SHIFT]});
    if (code > SumHi)      dac_sum = {1'b1, VarBits'(DacHi <<< DAC_SHIFT)};
    else if (code < SumLo) dac_sum = {1'b1, VarBits'(DacLo <<< DAC_SHIFT)};
    else                   dac_sum = {1'b0, code[DacCodeBits-1:0], {DAC_SHIFT{1'b0}}};
  endfunction

  function automatic logic [31:0] xorshift(input logic [31:0] x);
    logic [31:0] y;
    y = x ^ (x << 13);
    y = y ^ (y >> 17);
    xorshift = y ^ (y << 5);
  endfunction

  // one noise word: (sum of 4 bytes - 510) x scale / 2^16, round half up, saturated; in two
  // functions around the (registered) product
  function automatic logic signed [11:0] noise_centred(input logic [31:0] x);
    noise_centred = 12'(x[7:0]) + 12'(x[15:8]) + 12'(x[23:16]) + 12'(x[31:24]) - 12'sd510;
  endfunction

  function automatic logic signed [VarBits-1:0] noise_round(input logic signed [47:0] product);
    logic signed [31:0] w;
    w = 32'((product + 48'sd32768) >>> 16);
    if (w > 32'(VarMax))            noise_round = VarMax;
    else if (w < -32'sd8388608)     noise_round = VarMin;
    else                            noise_round = w[VarBits-1:0];
  endfunction

  // ---- state ---------------------------------------------------------------------------------
  state_e state_q;
  logic [3:0] load_q;
  logic [15:0] elapsed_q;
  logic [VarBits-1:0] dline_q [DELAY][Axes];
  logic [VarBits-1:0] dac_q [Axes], exc_q [Axes];   // DAC words and excitation of this update (U)
  logic [Axes-1:0] dac_clipped_q, ref_clip_q;       // clipped at U: the DAC; at U+1: DAC or sum
  logic [VarBits-1:0] ic_q [Axes];             // i_c of this update
  logic [VarBits-1:0] f_q [2];
  logic [VarBits-1:0] r_held_q [Axes], r_next_q [Axes], r_in_q [Axes];
  logic [VarBits-1:0] im_q [Axes], xb_q [Axes];
  logic [2*Axes-1:0] have_q;
  logic [2:0] req_q;                           // next request 0..4
  logic [2:0] res_q;                           // results in 0..4
  logic engine_done_q;
  logic [31:0] rng_q [Streams];
  logic [VarBits-1:0] meas_q [Axes], proc_q [Axes];
  logic [$clog2(PROCESS_HOLD + 1)-1:0] hold_q;
  logic draw_meas_q, draw_proc_q;
  logic [2:0] dac_clip_now_q;
  logic signed [29:0] part_lo_q [Streams];
  logic signed [26:0] part_hi_q [Streams];
  logic signed [47:0] product_q [Streams];
  logic [Axes*VarBits-1:0] adc_q;
  logic [31:0] dac_clip_q, adc_clip_q, clamp_q;
  logic done_q;
  logic [15:0] update_clocks_q;

  logic engine_busy, engine_done, engine_var_ready, engine_start;
  logic out_valid;
  logic [5:0] out_index;
  logic [VarBits-1:0] out_word;
  logic [31:0] engine_sat;
  logic engine_conflict;

  // outputs of the blocks this top does not use
  logic unused_saturated, unused_table_busy, unused_batch_done;
  logic [15:0] unused_engine_clocks, unused_batch_clocks;
  logic [7:0] unused_batch_requests, unused_batch_clamps;
  logic unused;
  assign unused = ^{unused_saturated, unused_table_busy, unused_batch_done, unused_engine_clocks,
                    unused_batch_clocks, unused_batch_requests, unused_batch_clamps, engine_busy};

  logic start_update;
  assign start_update = update_i && (state_q == StIdle);

  // the DAC of every channel at the update edge and which were clipped; the sum with the excitation
  logic [VarBits-1:0] dac_word [Axes];
  logic [Axes-1:0] dac_clip;
  logic [VarBits:0] ref_sum [Axes];             // from the registered DAC and excitation words
  for (genvar j = 0; j < Axes; j++) begin : g_dac
    logic [VarBits:0] code;
    assign code        = dac_convert(dac_i[j*VarBits +: VarBits]);
    assign dac_word[j] = code[VarBits-1:0];
    assign dac_clip[j] = code[VarBits];
    assign ref_sum[j]  = dac_sum(dac_q[j], exc_q[j]);
  end
  assign engine_start = (state_q == StLoad) && (load_q == 4'(Inputs - 1));

  // ---- engine variable port: the loader while loading, else the host ------------------------
  logic                engine_var_en, engine_var_we;
  logic [AddrBits-1:0] engine_var_addr;
  logic [VarBits-1:0]  engine_var_wdata, load_word;

  // The word of load k is chosen a clock ahead, in load k - 1 (load 0's at the update edge, where
  // i_c[0] is the delay line's oldest entry), and registered: the 16-way choice by load_q is not on
  // the path into the engine's variable RAMs, which spread over the chip. Each word is final by
  // then: i_c and f at the update edge, r_in at load 4 (written at loads 6..9).
  logic [VarBits-1:0] load_words [16];
  logic [VarBits-1:0] load_word_q;
  for (genvar k = 0; k < 16; k++) begin : g_load
    if (k < 4)       begin : g_ic assign load_words[k] = ic_q[k]; end
    else if (k < 6)  begin : g_f  assign load_words[k] = f_q[k - 4]; end
    else if (k < 10) begin : g_r  assign load_words[k] = r_in_q[k - 6]; end
    else             begin : g_z  assign load_words[k] = '0; end
  end
  always_ff @(posedge clk_i) begin
    if (start_update) load_word_q <= dline_q[DELAY-1][0];
    else if (state_q == StLoad) load_word_q <= load_words[load_q + 4'd1];
  end
  assign load_word = load_word_q;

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
  assign var_ready_o = engine_var_ready && (state_q == StIdle);

  plant_emulator #(
    .LANES      (LANES),
    .PROG_DEPTH (PROG_DEPTH),
    .IMAGE_DIR  (IMAGE_DIR)
  ) u_state_space (
    .clk_i              (clk_i),
    .rst_ni             (rst_ni),
    .update_i           (engine_start),
    .busy_o             (engine_busy),
    .done_o             (engine_done),
    .update_clocks_o    (unused_engine_clocks),
    .saturation_count_o (engine_sat),
    .conflict_o         (engine_conflict),
    .output_valid_o     (out_valid),
    .output_index_o     (out_index),
    .output_word_o      (out_word),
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
    .prog_rdata_o       (prog_rdata_o)
  );

  // ---- the forward force table ---------------------------------------------------------------
  logic req_valid, req_ready, res_valid, res_clamped;
  logic [VarBits-1:0] res_remainder;
  logic [1:0] res_tag;

  assign req_valid = (state_q == StRun) && (&have_q) && (req_q < 3'd4);

  interp_bilinear #(
    .TABLE_DIR     (TABLE_DIR),
    .TAG_BITS      (2),
    .TABLE_PLUSARG (2)
  ) u_table (
    .clk_i            (clk_i),
    .rst_ni           (rst_ni),
    .req_valid_i      (req_valid),
    .req_ready_o      (req_ready),
    .req_position_i   (xb_q[req_q[1:0]]),
    .req_force_i      (im_q[req_q[1:0]]),
    .req_tag_i        (req_q[1:0]),
    .res_valid_o      (res_valid),
    .res_current_o    (res_remainder),
    .res_clamped_o    (res_clamped),
    .res_saturated_o  (unused_saturated),
    .res_tag_o        (res_tag),
    .busy_o           (unused_table_busy),
    .batch_done_o     (unused_batch_done),
    .batch_clocks_o   (unused_batch_clocks),
    .batch_requests_o (unused_batch_requests),
    .batch_clamps_o   (unused_batch_clamps)
  );

  // the ADC of a sensor output in four registered steps: the word and its channel's measurement
  // noise as the engine writes them, their saturated sum, the rounded code, the clipped code as a
  // word (the sum a clock after the strobe: the channel mux and the adder never share a clock)
  logic [VarBits:0] adc_code;
  logic [VarBits-1:0] adc_word_q, adc_noise_q, adc_in_q;
  logic signed [VarBits:0] adc_round_q;
  logic [1:0] adc_ch0_q, adc_ch_q, adc_ch2_q;
  logic adc_valid0_q, adc_valid_q, adc_valid2_q;
  assign adc_code = adc_clip(adc_round_q);

  logic update_end;
  assign update_end = (state_q == StRun) && (engine_done_q || engine_done) && (res_q == 3'd4);

  // the noise products, two a stream (a draw times the low 17 bits of its scale, unsigned, and
  // times the scale >>> 17), each one MULT18X18D with its own registers: the draw's byte sum
  // loads the input registers at load 0, the products the output registers at load 1
  logic noise_operand_en, noise_product_en;
  assign noise_operand_en = (state_q == StLoad) && (load_q == 4'd0);
  assign noise_product_en = (state_q == StLoad) && (load_q == 4'd1);

  for (genvar s = 0; s < Streams; s++) begin : g_noise_product
    localparam logic signed [17:0] ScaleLo = (s < Axes) ? MeasLo : ProcLo;
    localparam logic signed [17:0] ScaleHi = (s < Axes) ? 18'(MeasHi) : 18'(ProcHi);
    logic signed [17:0] centred;
    logic signed [35:0] lo, hi;
    logic unused_top;
    assign centred = 18'(noise_centred(rng_q[s]));
    mult18_reg u_lo (.clk_i, .operand_en_i(noise_operand_en), .product_en_i(noise_product_en),
                     .a_i(centred), .b_i(ScaleLo), .p_o(lo));
    mult18_reg u_hi (.clk_i, .operand_en_i(noise_operand_en), .product_en_i(noise_product_en),
                     .a_i(centred), .b_i(ScaleHi), .p_o(hi));
    assign part_lo_q[s] = lo[29:0];   // |draw| <= 510: the products fit 30 and 27 bits
    assign part_hi_q[s] = hi[26:0];
    assign unused_top = ^{lo[35:30], hi[35:27]};
  end

  // ---- sequencing ----------------------------------------------------------------------------
  always_ff @(posedge clk_i or negedge rst_ni) begin
    if (!rst_ni) begin
      state_q         <= StIdle;
      load_q          <= '0;
      elapsed_q       <= '0;
      have_q          <= '0;
      req_q           <= '0;
      res_q           <= '0;
      engine_done_q   <= 1'b0;
      hold_q          <= '0;
      draw_meas_q     <= 1'b0;
      dac_clip_now_q  <= '0;
      dac_clipped_q   <= '0;
      ref_clip_q      <= '0;
      draw_proc_q     <= 1'b0;
      adc_q           <= '0;
      adc_word_q      <= '0;
      adc_noise_q     <= '0;
      adc_in_q        <= '0;
      adc_ch0_q       <= '0;
      adc_ch_q        <= '0;
      adc_valid0_q    <= 1'b0;
      adc_valid_q     <= 1'b0;
      adc_valid2_q    <= 1'b0;
      adc_round_q     <= '0;
      adc_ch2_q       <= '0;
      dac_clip_q      <= '0;
      adc_clip_q      <= '0;
      clamp_q         <= '0;
      done_q          <= 1'b0;
      update_clocks_q <= '0;
      for (int j = 0; j < Axes; j++) begin
        ic_q[j] <= '0; r_held_q[j] <= '0; r_next_q[j] <= '0; r_in_q[j] <= '0;
        dac_q[j] <= '0; exc_q[j] <= '0;
        im_q[j] <= '0; xb_q[j] <= '0; meas_q[j] <= '0; proc_q[j] <= '0;
        for (int d = 0; d < DELAY; d++) dline_q[d][j] <= '0;
      end
      f_q[0] <= '0;
      f_q[1] <= '0;
      for (int s = 0; s < Streams; s++) begin
        rng_q[s] <= 32'(s + 1);
        product_q[s] <= '0;
      end
    end else begin
      done_q <= update_end;
      dac_clip_q <= dac_clip_q + 32'(dac_clip_now_q);
      // the clipped channels: flagged at U (the DAC) and U+1 (DAC or sum), counted at U+2, added at U+3
      dac_clip_now_q <= (state_q == StLoad && load_q == 4'd1)
                        ? 3'(ref_clip_q[0]) + 3'(ref_clip_q[1]) + 3'(ref_clip_q[2]) + 3'(ref_clip_q[3]) : '0;
      if (seed_load_i) begin
        for (int s = 0; s < Streams; s++) begin
          rng_q[s] <= ((seed_i ^ (32'h9E3779B9 * 32'(s + 1))) == 32'd0) ? 32'd1
                      : (seed_i ^ (32'h9E3779B9 * 32'(s + 1)));
        end
      end
      if (start_update) begin
        state_q   <= StLoad;
        load_q    <= '0;
        elapsed_q <= 16'd1;
        have_q    <= '0;
        req_q     <= '0;
        res_q     <= '0;
        engine_done_q <= 1'b0;
        // DAC and excitation registered (their sum goes into the delay line at U+1); the line
        // shifts; i_c = the oldest entry
        dac_clipped_q <= dac_clip;
        for (int j = 0; j < Axes; j++) begin
          dac_q[j] <= dac_word[j];
          exc_q[j] <= excitation_i[j*VarBits +: VarBits];
          for (int d = DELAY - 1; d > 0; d--) dline_q[d][j] <= dline_q[d-1][j];
          ic_q[j] <= dline_q[DELAY-1][j];
        end
        // noise draws: measurement every update, process every PROCESS_HOLD updates; the
        // generators step here, their words follow in the load clocks (below)
        draw_meas_q <= noise_en_i;
        draw_proc_q <= noise_en_i && (hold_q == '0);
        if (noise_en_i) begin
          for (int s = 0; s < Axes; s++) rng_q[s] <= xorshift(rng_q[s]);
          if (hold_q == '0) begin
            for (int s = 0; s < Axes; s++) rng_q[Axes + s] <= xorshift(rng_q[Axes + s]);
          end
          hold_q <= (hold_q == $bits(hold_q)'(PROCESS_HOLD - 1)) ? '0 : hold_q + 1'b1;
        end
        f_q[0] <= disturbance_i[0 +: VarBits];
        f_q[1] <= disturbance_i[VarBits +: VarBits];
      end else if (state_q != StIdle) begin
        elapsed_q <= elapsed_q + 1'b1;
      end
      // the amplifiers' current reference of this update, in its own register stage (U+1)
      if (state_q == StLoad && load_q == 4'd0) begin
        for (int j = 0; j < Axes; j++) begin
          dline_q[0][j] <= ref_sum[j][VarBits-1:0];
          ref_clip_q[j] <= dac_clipped_q[j] | ref_sum[j][VarBits];
        end
      end
      // the noise words, one stage a load clock: byte sums and the two partial products (loads 0
      // and 1, in the DSPs above), their sum, rounded and saturated words (0 with the noise
      // off); then the remainder inputs (written into the engine from load 6 on)
      if (state_q == StLoad && load_q == 4'd2) begin
        for (int s = 0; s < Streams; s++) product_q[s] <= (48'(part_hi_q[s]) <<< 17) + 48'(part_lo_q[s]);
      end
      if (state_q == StLoad && load_q == 4'd3) begin
        for (int s = 0; s < Axes; s++) begin
          if (!draw_meas_q) meas_q[s] <= '0;
          else meas_q[s] <= noise_round(product_q[s]);
          if (!draw_meas_q) proc_q[s] <= '0;          // noise off: no process force either
          else if (draw_proc_q) proc_q[s] <= noise_round(product_q[Axes + s]);
        end
      end
      if (state_q == StLoad && load_q == 4'd4) begin
        for (int j = 0; j < Axes; j++) r_in_q[j] <= sat_add(r_held_q[j], proc_q[j]);
      end
      if (state_q == StLoad) begin
        load_q <= load_q + 1'b1;
        if (engine_start) state_q <= StRun;
      end
      if (state_q == StRun) begin
        if (engine_done) engine_done_q <= 1'b1;
        adc_valid0_q <= out_valid && (out_index < 6'd4);
        adc_valid_q  <= adc_valid0_q;
        adc_valid2_q <= adc_valid_q;
        if (adc_valid0_q) begin
          adc_in_q <= sat_add(adc_word_q, adc_noise_q);
          adc_ch_q <= adc_ch0_q;
        end
        adc_round_q  <= adc_round(adc_in_q);
        adc_ch2_q    <= adc_ch_q;
        if (adc_valid2_q) begin
          for (int j = 0; j < Axes; j++) begin   // constant part-selects (no index multiply)
            if (adc_ch2_q == 2'(j)) adc_q[j*VarBits +: VarBits] <= adc_code[VarBits-1:0];
          end
          adc_clip_q <= adc_clip_q + 32'(adc_code[VarBits]);
        end
        if (out_valid) begin
          if (out_index < 6'd4) begin
            adc_word_q  <= out_word;
            adc_noise_q <= meas_q[out_index[1:0]];
            adc_ch0_q   <= out_index[1:0];
          end else if (out_index < 6'd8) begin
            im_q[out_index[1:0]] <= out_word;
            have_q[{1'b0, out_index[1:0]}] <= 1'b1;
          end else if (out_index < 6'd12) begin
            xb_q[out_index[1:0]] <= out_word;
            have_q[{1'b1, out_index[1:0]}] <= 1'b1;
          end
        end
        if (req_valid && req_ready) req_q <= req_q + 1'b1;
        if (res_valid) begin
          r_next_q[res_tag] <= res_remainder;
          res_q <= res_q + 1'b1;
          clamp_q <= clamp_q + 32'(res_clamped);
        end
        if (update_end) begin
          state_q <= StIdle;
          update_clocks_q <= elapsed_q;
          for (int j = 0; j < Axes; j++) r_held_q[j] <= r_next_q[j];
        end
      end
    end
  end

  assign adc_o                  = adc_q;
  assign busy_o                 = (state_q != StIdle);
  assign done_o                 = done_q;
  assign update_clocks_o        = update_clocks_q;
  assign dac_clip_count_o       = dac_clip_q;
  assign adc_clip_count_o       = adc_clip_q;
  assign table_clamp_count_o    = clamp_q;
  assign mac_saturation_count_o = engine_sat;
  assign conflict_o             = engine_conflict;
  assign output_valid_o         = out_valid;
  assign output_index_o         = out_index;
  assign output_word_o          = out_word;

endmodule
